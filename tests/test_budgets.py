"""Instrument noise budgets: named levels against the formula, scalings, tables, grid records."""

import argparse
import math

import numpy as np
import pytest
from conftest import needs

from memforecast.physics import noise
from memforecast.errors import InputError
from memforecast.grid.build import GridConfig
from memforecast.runtime.provenance import file_checksum

C = 299792458.0
L = 2.5e9
#: The levels of docs/noise.md (lisaanalysistools detector.py l.696-699, LDC AnalyticNoise), written out here.
LEVELS = {"scirdv1": (3.0e-15, 15.0e-12), "proposal": (3.0e-15, 10.0e-12), "mrdv1": (2.4e-15, 10.0e-12),
          "mrd_mfr": (2.7e-15, 13.5e-12), "sangria": (2.4e-15, 7.9e-12)}
direct = needs("pyseobnr", "lisaorbits")


def closed_form(f, channel, tdi, acc, oms):
    """S_A (= S_E) or S_T of the LDC shapes with amplitudes acc [m/s^2/rtHz], oms [m/rtHz], written out."""
    x = 2 * math.pi * f * L / C
    s_pm = acc**2 * (1 + (0.4e-3 / f) ** 2) * (1 + (f / 8e-3) ** 4) / (2 * math.pi * f * C) ** 2
    s_op = oms**2 * (1 + (2e-3 / f) ** 4) * (2 * math.pi * f / C) ** 2
    if channel == "T":
        s = math.sin(x / 2) ** 2
        value = 32 * math.sin(x) ** 2 * s * (4 * s_pm * s + s_op)
    else:
        value = 8 * math.sin(x) ** 2 * (2 * s_pm * (3 + 2 * math.cos(x) + math.cos(2 * x)) + s_op * (2 + math.cos(x)))
    return value * (4 * math.sin(2 * x) ** 2 if tdi == "2.0" else 1.0)


def test_the_budgets_are_the_listed_ones():
    assert set(noise.NOISE_BUDGETS) == set(LEVELS)
    assert noise.DEFAULT_NOISE_BUDGET == "scirdv1"
    for name, budget in noise.NOISE_BUDGETS.items():
        assert (budget.acc_asd, budget.oms_asd) == LEVELS[name]
        assert "LDC" in budget.source


@pytest.mark.parametrize("name", sorted(LEVELS))
@pytest.mark.parametrize("f", [1.3e-4, 1e-3, 4.7e-3, 2.2e-2, 0.071])
def test_named_budget_psd_matches_the_formula(name, f):
    acc, oms = LEVELS[name]
    for tdi in ("1.5", "2.0"):
        for channel in "AET":
            assert noise.psd(f, channel, tdi, noise_budget=name) == pytest.approx(
                closed_form(f, channel, tdi, acc, oms), rel=1e-12)


def test_default_is_scird_bit_for_bit():
    f = np.geomspace(1e-4, 0.1, 301)
    for channel in "AET":
        default = noise.reduced_psd(f, channel)
        assert np.array_equal(default, noise.reduced_psd(f, channel, noise_budget="SciRDv1"))
        assert np.array_equal(default, noise.reduced_psd(f, channel, noise_budget={"acc_scale": 1.0}))
    assert noise.DEFAULT_INSTRUMENT.is_default and not noise.instrument_noise("mrdv1").is_default


def test_psd_is_linear_in_each_squared_amplitude():
    f = np.geomspace(1e-4, 0.1, 97)
    for channel in "AET":
        def s(ka, ko):
            return noise.reduced_psd(f, channel, noise_budget={"budget": "mrdv1", "acc_scale": ka, "oms_scale": ko})
        base = s(1.0, 1.0)
        acc_part = (s(2.0, 1.0) - base) / 3.0
        oms_part = (s(1.0, 2.0) - base) / 3.0
        assert np.allclose(acc_part + oms_part, base, rtol=1e-10, atol=0)
        assert np.allclose(s(3.0, 0.5), 9.0 * acc_part + 0.25 * oms_part, rtol=1e-10, atol=0)
        assert np.allclose(s(1.7, 1.7), 1.7**2 * base, rtol=1e-13, atol=0)


def test_explicit_amplitudes_are_the_budget_they_equal():
    f = np.geomspace(1e-4, 0.1, 51)
    explicit = noise.instrument_noise(acc_amplitude=2.4e-15, oms_amplitude=10e-12)
    assert np.array_equal(noise.reduced_psd(f, "A", noise_budget=explicit),
                          noise.reduced_psd(f, "A", noise_budget="mrdv1"))
    assert not explicit.is_named and "custom" in explicit.describe()
    scaled = noise.instrument_noise("sangria", acc_scale=2.0)
    assert scaled.amplitudes == (4.8e-15, 7.9e-12) and "acc x 2" in scaled.describe()


def write_table(path, f, instrument, tdi="2.0", header="f_hz,A,E,T"):
    rows = [header] + [",".join(repr(float(v)) for v in (fi, *(noise.psd(fi, c, tdi, noise_budget=instrument)
                                                                for c in "AET"))) for fi in f]
    path.write_text("# a tabulated PSD\n" + "\n".join(rows) + "\n")
    return str(path)


def test_table_of_an_analytic_budget_reproduces_it(tmp_path):
    table = write_table(tmp_path / "mrdv1.csv", np.geomspace(0.9e-4, 0.11, 3000), "mrdv1")
    f = np.geomspace(1e-4, 0.1, 2001)
    tab = noise.instrument_noise(psd_file=table, tdi="2.0")
    for channel in "AET":
        ratio = noise.reduced_psd(f, channel, noise_budget=tab) / noise.reduced_psd(f, channel, noise_budget="mrdv1")
        assert np.max(np.abs(ratio - 1)) < 1e-4
    # the same file read as TDI 1.5 divides by another factor: not the same noise
    wrong = noise.instrument_noise(psd_file=table, tdi="1.5")
    assert not np.allclose(noise.reduced_psd(f, "A", noise_budget=wrong), noise.reduced_psd(f, "A", noise_budget="mrdv1"),
                           rtol=0.1, atol=0)
    assert tab.to_dict()["psd_sha256"] == file_checksum(table) and tab.tabulated


def test_table_is_never_extrapolated(tmp_path):
    table = write_table(tmp_path / "short.csv", np.geomspace(2e-4, 0.1, 200), "scirdv1")
    tab = noise.instrument_noise(psd_file=table)
    with pytest.raises(InputError, match=r"covers \[0.0002, 0.1\] Hz, but the computation needs \[0.0001, 0.1\] Hz"):
        noise.reduced_psd(np.geomspace(1e-4, 0.1, 10), "A", noise_budget=tab)


@pytest.mark.parametrize("text, match", [
    ("f_hz,A,E\n1e-4,1,1\n", r"line 1: header 'f_hz,A,E'; the columns must be f_hz,A,E,T"),
    ("f_hz,A,E,T\n1e-4,1,1,1\n2e-4,1,x,1\n", r"line 3 column E: 'x' is not a finite number > 0"),
    ("f_hz,A,E,T\n1e-4,1,1,1\n2e-4,1,0,1\n", r"line 3 column E: '0' .*zeros of the TDI factor"),
    ("f_hz,A,E,T\n2e-4,1,1,1\n1e-4,1,1,1\n", r"line 3 column f_hz: 0.0001 does not exceed .*sort the rows"),
    ("f_hz,A,E,T\n1e-4,1,1,1\n2e-4,1,1\n", r"line 3: 3 values, the header has 4"),
    ("f_hz,A,E,T\n1e-4,1,1,1\n", r"at least two rows"),
])
def test_bad_tables_name_line_and_column(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as error:
        noise.instrument_noise(psd_file=str(path))
    assert str(path) in str(error.value)


def test_bad_choices_are_refused(tmp_path):
    with pytest.raises(InputError, match=r"unknown noise budget 'cbe'; use one of scirdv1, proposal, mrdv1"):
        noise.instrument_noise("cbe")
    with pytest.raises(InputError, match="the acceleration scale must be a finite number > 0"):
        noise.instrument_noise(acc_scale=-1)
    with pytest.raises(InputError, match="No such file"):
        noise.instrument_noise(psd_file=str(tmp_path / "missing.csv"))
    table = write_table(tmp_path / "t.csv", np.geomspace(1e-4, 0.1, 50), "scirdv1")
    with pytest.raises(InputError, match="is the whole instrument noise: drop a noise budget"):
        noise.instrument_noise("mrdv1", psd_file=table)
    with pytest.raises(InputError, match="the file changed"):
        noise.instrument_noise(psd_file=table, psd_sha256="0" * 64)
    with pytest.raises(InputError, match="no single-link terms"):
        noise.single_link_noises(1e-3, noise.instrument_noise(psd_file=table))


def test_grid_config_leaves_the_default_out_and_records_a_table(tmp_path):
    default = GridConfig()
    assert not set(GridConfig.NOISE_DEFAULTS) & set(default.to_dict())
    assert GridConfig.from_stored(default.to_dict()).instrument().is_default  # old files: SciRD
    mrd = GridConfig(noise_budget="MRDv1")
    assert mrd.to_dict()["noise_budget"] == "mrdv1" and mrd.digest() != default.digest()
    assert GridConfig(acc_scale=1.5).digest() not in (default.digest(), mrd.digest())
    table = write_table(tmp_path / "t.csv", np.geomspace(1e-4, 0.1, 50), "scirdv1")
    config = GridConfig(noise_psd=table)
    assert config.to_dict()["noise_psd_sha256"] == file_checksum(table)
    assert GridConfig.from_dict(config.to_dict()).digest() == config.digest()
    with open(table, "a") as handle:
        handle.write("0.2,1,1,1\n")
    assert GridConfig(noise_psd=table).digest() != config.digest()  # an edited table is another configuration
    with pytest.raises(InputError, match="the file changed"):
        config.instrument()
    with pytest.raises(InputError, match="whole instrument noise"):
        GridConfig(noise_psd=table, noise_budget="sangria")


def test_direct_options_and_contradictions_follow_the_record(tmp_path):
    from memforecast.cli import PHYSICS_FLAGS
    from memforecast.commands import grid_contradictions
    from memforecast.grid.accuracy import direct_options

    meta = {"waveform": {"model": "SEOBNRv5HM", "modes": "all", "memory_terms": "all", "dt_M": 0.5},
            "noise": {"model": "SciRD analytic", "tdi": "2.0", "galactic": False, "observation_years": 4.0},
            "band_hz": [1e-4, 0.1], "build": {"config": {"n_cycles": 10.0}}}
    mrd = {**meta, "noise": {**meta["noise"], "instrument": noise.instrument_noise("mrdv1").to_dict()}}
    assert "noise_budget" not in direct_options(meta)  # a file without the record: SciRD
    assert noise.as_instrument_noise(direct_options(mrd)["noise_budget"]) == noise.instrument_noise("mrdv1")

    def found(meta, **given):
        return grid_contradictions(meta, given, PHYSICS_FLAGS)

    assert found(meta, noise_budget="scirdv1") == [] and found(mrd, noise_budget="mrdv1") == []
    assert found(mrd, acc_amplitude=2.4e-15, oms_amplitude=1e-11) == []
    assert "--noise-budget gives MRDv1 analytic" in found(meta, noise_budget="mrdv1")[0]
    assert "built before budgets existed" in found(meta, noise_budget="mrdv1")[0]
    assert "grid's instrument noise is SciRD analytic" in found(mrd, noise_budget="scirdv1")[0]
    assert found(mrd, acc_scale=1.1)[0].startswith("--acc-scale gives custom (SciRD acc x 1.1)")
    table = write_table(tmp_path / "t.csv", np.geomspace(1e-4, 0.1, 50), "mrdv1")
    tab = {**meta, "noise": {**meta["noise"], "instrument": noise.instrument_noise(psd_file=table).to_dict()}}
    assert found(tab, noise_psd=table) == [] and found(tab, noise_budget="mrdv1") != []
    assert direct_options(tab)["noise_budget"]["psd_sha256"] == file_checksum(table)
    (tmp_path / "t.csv").unlink()
    with pytest.raises(InputError, match="No such file"):
        direct_options(tab)


@direct
def test_snr_scales_as_inverse_root_psd_and_a_table_reproduces_the_budget(reference, tmp_path):
    from memforecast.physics.snr import compute_snr

    base = compute_snr(**reference, noise_budget="mrdv1")
    scaled = compute_snr(**reference, noise_budget={"budget": "mrdv1", "acc_scale": 1.6, "oms_scale": 1.6})
    assert scaled.snr_mem == pytest.approx(base.snr_mem / 1.6, rel=1e-12)
    assert scaled.snr_tot == pytest.approx(base.snr_tot / 1.6, rel=1e-12)
    table = write_table(tmp_path / "mrdv1.csv", np.geomspace(1e-4, 0.1, 3000), "mrdv1")
    tab = compute_snr(**reference, noise_budget={"psd_file": table})
    assert tab.snr_mem == pytest.approx(base.snr_mem, rel=1e-5)
    assert tab.snr_tot == pytest.approx(base.snr_tot, rel=1e-5)
    default = compute_snr(**reference)
    assert default.snr_mem < base.snr_mem  # SciRD is the noisier budget
    assert "noise" not in default.to_dict() and base.to_dict()["noise"]["budget"] == "mrdv1"


@needs("pyseobnr", "lisaorbits")
def test_a_budget_grid_records_its_noise_and_matches_the_direct_snr(tmp_path, rng):
    """A small grid built with MRDv1: its metadata say so (and read back), and its SNRs are the direct
    MRDv1 ones (through grids validate's direct options), not the SciRD ones."""
    from test_grid import SMALL

    from memforecast.grid.accuracy import direct_options
    from memforecast.grid.build import build_grid
    from memforecast.grid.interp import instrument_record, load_grid_file as load_grid
    from memforecast.physics.snr import compute_snr

    meta = build_grid(GridConfig(**SMALL, noise_budget="mrdv1"), str(tmp_path / "mrdv1.parquet"), workers=2)
    grid = load_grid(str(tmp_path / "mrdv1.parquet"))
    assert instrument_record(grid.meta) == noise.instrument_noise("mrdv1").to_dict() == meta["noise"]["instrument"]
    assert grid.meta["noise"]["model"] == "MRDv1 analytic (OMS 10 pm/rtHz, acceleration 2.4 fm/s^2/rtHz)"
    assert GridConfig.from_stored(grid.meta["build"]["config"]).instrument() == noise.instrument_noise("mrdv1")
    assert "noise=MRDv1" in grid.describe()
    options = direct_options(grid.meta)
    errors, gains = [], []
    for _ in range(6):
        mass = 10 ** rng.choice([5.0, 6.0, 7.0])
        q, c1, c2 = rng.choice([1.5, 3.0]), rng.choice([0.0, 0.5]), rng.choice([-0.3, 0.3])
        iota, phi, psi = math.acos(rng.uniform(-1, 1)), rng.uniform(0, 2 * math.pi), rng.uniform(0, math.pi)
        ra, dec, tc = rng.uniform(0, 2 * math.pi), math.asin(rng.uniform(-1, 1)), rng.uniform(0, 1.3e8)
        point = dict(mass_msun=mass, q=q, chi1z=c1, chi2z=c2, distance_mpc=3e3, inclination=iota, phase=phi,
                     psi=psi, ra=ra, dec=dec, t_c=tc)
        mrd = compute_snr(**point, **options)
        scird = compute_snr(**point, **{k: v for k, v in options.items() if k != "noise_budget"})
        _, mem = grid.snr(mass, q, c1, c2, 3e3, iota, phi, psi, ra, dec, tc)
        errors.append(float(mem) / mrd.snr_mem - 1)
        gains.append(mrd.snr_mem / scird.snr_mem - 1)
    assert np.max(np.abs(errors)) < 0.03
    assert np.min(gains) > 0.1  # the two budgets differ by far more than the grid's error
