"""The top-level API (``import memforecast as mf``): the command line's numbers, from a notebook's calls."""

import filecmp
import json
import os
import subprocess
import sys

import pytest

import memforecast as mf
from memforecast.cli import main
from memforecast.commands import OutsideGridError
from memforecast.grid.registry import GridNotBuiltError

SHIPPED = os.path.join(os.path.dirname(__file__), "..", "grids", "default.parquet")
shipped_grid = pytest.mark.skipif(not os.path.isfile(SHIPPED), reason="no shipped grid in this checkout")
#: The paper's reference binary as `memforecast snr` takes it (tests/test_cli.py BASE).
BINARY = dict(mass_msun=1e6, q=1.5, chi1z=0.4, chi2z=0.4, distance_mpc=1e4, inclination=1.047, phase=1.0, psi=0.0,
              ra=0.74, dec=0.29)


def test_import_stays_light_and_names_are_listed():
    """``import memforecast`` loads no numba, pyseobnr or matplotlib; every API name resolves on first use."""
    code = ("import sys, memforecast as mf; heavy = [m for m in ('numba', 'pyseobnr', 'matplotlib', 'pandas') "
            "if m in sys.modules]; assert not heavy, heavy; print(sorted(mf.__all__))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    names = eval(out)
    assert "__version__" in names and isinstance(mf.__version__, str)
    for name in set(names) - {"__version__"}:  # each name is the function or class of that name, not another
        obj = getattr(mf, name)
        assert callable(obj) and obj.__name__ == name and obj.__module__.startswith("memforecast."), name
    assert {"compute_snr", "load_grid", "load_models", "run_forecasts", "run_systematics", "fisher_matrix"} <= set(names)
    assert "Returns" in mf.run_forecasts.__doc__ and "universes" in mf.run_forecasts.__doc__
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        mf.nothing


@shipped_grid
def test_snr_from_grid_is_snr_grid_json(capsys):
    """``mf.snr_from_grid`` gives ``memforecast snr --grid --json``'s record, value for value."""
    flags = ["--mass", "1e6", "--q", "1.5", "--chi1", "0.4", "--chi2", "0.4", "--distance", "1e4",
             "--inclination", "1.047", "--phase", "1", "--psi", "0", "--ra", "0.74", "--dec", "0.29"]
    assert main(["snr", *flags, "--grid", "default", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    api = mf.snr_from_grid("default", **BINARY).to_dict()
    assert api == cli
    source = mf.snr_from_grid(mf.load_grid(), **BINARY, mass_frame="source")
    assert source.mass_msun == pytest.approx(1e6 * (1 + source.redshift))


@shipped_grid
def test_snr_from_grid_refuses_points_outside_and_bad_sky():
    grid = mf.load_grid()
    with pytest.raises(OutsideGridError, match="lies outside the grid on q") as error:
        mf.snr_from_grid(grid, **{**BINARY, "q": 12.0})
    assert "--" not in str(error.value)  # a library error quotes no command-line flag
    with pytest.raises(mf.InputError, match="sky position"):
        mf.snr_from_grid(grid, **{k: v for k, v in BINARY.items() if k != "dec"})


def test_a_registered_grid_that_is_not_built_names_the_command(tmp_path, monkeypatch):
    from conftest import TINY_GRID_TOML

    monkeypatch.setenv("MEMFORECAST_CACHE", str(tmp_path / "cache"))
    config = tmp_path / "tiny.toml"
    config.write_text(TINY_GRID_TOML)
    assert main(["grids", "register", "tiny-api", str(config)]) == 0
    with pytest.raises(GridNotBuiltError, match="memforecast grids build tiny-api") as error:
        mf.load_grid("tiny-api")
    assert "build_missing=True" in str(error.value) and "--build-missing" not in str(error.value)


@shipped_grid
def test_run_forecasts_writes_the_bytes_of_the_command(tmp_path):
    """``mf.run_forecasts(...).write(dir)`` and ``memforecast forecast`` with the same options give the same files,
    byte for byte, and the result's tables are those files' content."""
    import pandas as pd

    options = ["--model", "heavy-delays-nosn", "--model", "light-short-nosn", "--years", "4", "--universes", "60",
               "--seed", "3", "--no-progress"]
    assert main(["forecast", *options, "--out", str(tmp_path / "cli")]) == 0
    fc = mf.run_forecasts(names=["heavy-delays-nosn", "light-short-nosn"], years=[4], universes=60, seed=3)
    paths = fc.write(str(tmp_path / "api"))
    names = sorted(os.listdir(tmp_path / "cli"))
    assert names == sorted(os.path.basename(p) for p in paths)
    _, mismatch, errors = filecmp.cmpfiles(tmp_path / "cli", tmp_path / "api", names, shallow=False)
    assert not mismatch and not errors, mismatch + errors
    assert fc.table.equals(pd.read_parquet(tmp_path / "api" / "forecast.parquet"))
    figure = fc.plot()
    assert type(figure).__name__ == "Figure" and len(figure.axes) >= 1
    with pytest.raises(mf.InputError, match="no 10-year forecast"):
        fc.plot("counts", years=10)


@shipped_grid
def test_snr_from_grid_takes_binaries_and_arrays():
    """A ``Binary`` gives the numbers of its parameters; several binaries give, each, the numbers of one alone."""
    from memforecast.physics.params import REFERENCE_BINARY, Binary

    grid = mf.load_grid()
    rest = {k: v for k, v in REFERENCE_BINARY.items() if k not in ("ra", "dec")}
    binary = Binary.from_equatorial(REFERENCE_BINARY["ra"], REFERENCE_BINARY["dec"], **rest)
    spelt = mf.snr_from_grid(grid, **REFERENCE_BINARY)
    assert mf.snr_from_grid(grid, binary) == spelt
    binaries = [binary, binary.with_(q=2.0, distance_mpc=3e4), binary.with_(chi1z=-0.5)]
    many = mf.snr_from_grid(grid, binaries)
    assert many.snr_tot.shape == many.snr_mem.shape == many.redshift.shape == (3,)
    for i, one in enumerate(binaries):
        alone = mf.snr_from_grid(grid, one)
        assert (many.snr_tot[i], many.snr_mem[i], many.mass_msun[i]) == (alone.snr_tot, alone.snr_mem, alone.mass_msun)
    assert len(set(many.snr_mem)) == 3
    arrays = mf.snr_from_grid(grid, **{**REFERENCE_BINARY, "q": [1.5, 2.0], "distance_mpc": [[1e4], [3e4]]})
    assert arrays.snr_mem.shape == (2, 2) and arrays.snr_mem[0, 0] == spelt.snr_mem
    with pytest.raises(mf.InputError, match=r"snr_from_grid: the arrays have different lengths "
                                            r"\(mass_msun: length 2; q: length 3\)"):
        mf.snr_from_grid("default", **{**BINARY, "mass_msun": [1e6, 2e6], "q": [1.5, 2.0, 3.0]})
    with pytest.raises(OutsideGridError, match=r"\(1 of 2; the first, detector-frame M=1e\+06 Msun, q=12,"):
        mf.snr_from_grid(grid, [binary, binary.with_(q=12.0)])


def test_the_waveform_model_is_model_in_every_call():
    """``waveform=`` (the command line's --waveform) is refused by name, before any work, wherever it may be tried."""
    for call in (mf.compute_snr, mf.fisher_matrix, mf.run_fisher, mf.run_noise_study):
        with pytest.raises(mf.InputError, match=r"takes no `waveform`: the waveform model is `model`") as error:
            call(**BINARY, waveform="IMRPhenomTHM")
        assert call.__name__ in str(error.value) and error.value.parameter == "waveform"
    with pytest.raises(mf.InputError, match=r"snr_from_grid\(\) takes no `waveform`: .*a grid fixes its waveform model"):
        mf.snr_from_grid("default", **BINARY, waveform="IMRPhenomTHM")
    with pytest.raises(mf.InputError, match=r"fisher_matrix\(\) takes no keyword `n_cylces`"):
        mf.fisher_matrix(**BINARY, n_cylces=8)
