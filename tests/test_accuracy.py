"""A grid's measured accuracy: the sample, the direct settings, worker invariance, the stored record, the CLI."""

import json
import os
import shutil

import numpy as np
import pytest
from conftest import TINY_GRID_TOML, require

from memforecast.cli import main
from memforecast.errors import InputError
from memforecast.grid import accuracy, registry, schema
from memforecast.grid.build import GridConfig, build_grid
from memforecast.grid.interp import load_grid_file as load_grid
from memforecast.physics.snr import compute_snr

TINY = TINY_GRID_TOML
N = 9


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny grid built from its TOML, and its accuracy measured on one and on two workers."""
    require("pyseobnr", "lisaorbits")
    root = tmp_path_factory.mktemp("accuracy")
    config = root / "tiny.toml"
    config.write_text(TINY)
    path = str(root / "tiny.parquet")
    build_grid(GridConfig.from_toml(str(config)), path, workers=2)
    grid = load_grid(path)
    one = accuracy.measure_accuracy(grid, N, seed=3, workers=1)
    two = accuracy.measure_accuracy(grid, N, seed=3, workers=2)
    return {"root": root, "config": config, "path": path, "grid": grid, "one": one, "two": two}


def test_sample_covers_the_whole_grid_with_the_stated_law(tiny):
    grid = tiny["grid"]
    points = accuracy.sample_points(grid, 4000, seed=1)
    again = accuracy.sample_points(grid, 4000, seed=1)
    assert all(np.array_equal(points[k], again[k]) for k in accuracy.PARAMETERS)
    assert not np.array_equal(points["q"], accuracy.sample_points(grid, 4000, seed=2)["q"])
    log_mass = np.log10(points["mass_msun"])
    for values, axis in ((log_mass, grid.log10_mass), (points["q"], grid.q), (points["chi1z"], grid.chi1z),
                         (points["chi2z"], grid.chi2z)):
        lo, hi = axis[0], axis[-1]
        assert values.min() >= lo and values.max() <= hi
        # uniform over the whole axis (not its interior): every tenth of it holds ~10 %
        counts = np.histogram(values, bins=10, range=(lo, hi))[0]
        assert np.all(np.abs(counts / values.size - 0.1) < 0.025)
    d = np.log10(points["distance_mpc"])
    assert d.min() >= np.log10(3e3) and d.max() <= np.log10(3e4) and abs(np.median(d) - np.log10(3e3 * 10 ** 0.5)) < 0.03
    # isotropic: cos(iota) and sin(beta) uniform, so their means vanish and |mean| of cos^2 is 1/3
    for values in (np.cos(points["inclination"]), np.sin(points["ecliptic_latitude"])):
        assert abs(values.mean()) < 0.03 and abs(np.mean(values ** 2) - 1 / 3) < 0.02
    years = grid.meta["noise"]["observation_years"]
    assert points["t_c"].min() >= 0 and points["t_c"].max() <= years * 3.15581e7


def test_direct_options_are_the_grids_own_settings(tiny):
    meta = tiny["grid"].meta
    options = accuracy.direct_options(meta)
    config = meta["build"]["config"]
    assert options["model"] == config["waveform"] and options["dt"] == config["dt"]
    assert options["n_cycles"] == config["n_cycles"] and options["galactic"] is config["galactic"]
    assert options["observation_years"] == config["observation_years"] and options["tdi"] == config["tdi"]
    assert (options["f_min_hz"], options["f_max_hz"]) == (config["f_min_hz"], config["f_max_hz"])
    galactic = {**meta, "noise": {**meta["noise"], "galactic": True, "observation_years": 10.0}}
    assert accuracy.direct_options(galactic)["galactic"] and accuracy.direct_options(galactic)["observation_years"] == 10
    unknown = {**meta, "noise": {**meta["noise"], "galactic_normalisation": "10/3"}}
    with pytest.raises(InputError, match=r"noise settings \['galactic_normalisation'\] have no compute_snr option"):
        accuracy.direct_options(unknown)


def test_result_is_the_same_on_any_number_of_workers(tiny):
    one, two = tiny["one"], tiny["two"]
    assert np.array_equal(one.direct, two.direct) and np.array_equal(one.looked_up, two.looked_up)
    assert {k: v for k, v in one.record.items()} == two.record


def test_record_summarises_the_points_and_its_worst_point_is_reproduced(tiny):
    result, grid = tiny["one"], tiny["grid"]
    frame = result.frame()
    assert len(frame) == N and {"mass_msun", "distance_mpc", "inclination_rad", "t_c_s", "snr_mem_rel_error"} <= set(frame)
    for name, j in (("snr_tot", 0), ("snr_mem", 1)):
        s = result.record[name]
        counted = frame[frame[f"{name}_counted"]]
        assert s["count"] == len(counted) == int(np.sum(result.direct[:, j] > accuracy.THRESHOLDS[name]))
        if s["count"]:
            assert s["max"] == pytest.approx(counted[f"{name}_rel_error"].max(), rel=1e-12)
            assert s["median"] <= s["p95"] <= s["max"]
            assert s["passed"] == (s["p95"] <= 0.01 and s["max"] <= 0.03)
            assert s["worst"][0]["rel_error"] == pytest.approx(s["max"], rel=1e-12)
            assert len(s["worst"]) == min(3, s["count"])
    assert result.record["snr_tot"]["count"] > 0
    worst = result.record["snr_tot"]["worst"][0]
    binary = {name: worst[accuracy.COLUMNS[name]] for name in accuracy.PARAMETERS}
    direct = compute_snr(**binary, **accuracy.direct_options(grid.meta))
    assert direct.snr_tot == pytest.approx(worst["snr_tot_direct"], rel=1e-12)
    prepared = grid.prepare(binary["mass_msun"], binary["q"], binary["chi1z"], binary["chi2z"])
    tot, _ = grid.evaluate(prepared, [0], binary["distance_mpc"], binary["inclination"], binary["phase"], binary["psi"],
                           binary["ecliptic_longitude"], binary["ecliptic_latitude"], binary["t_c"])
    assert tot[0] == pytest.approx(worst["snr_tot_grid"], rel=1e-12)


def test_stored_record_round_trips_and_keeps_the_data_checksum(tiny, tmp_path):
    path = str(tmp_path / "copy.parquet")
    shutil.copyfile(tiny["path"], path)
    columns, aux, before = schema.read_grid(path)
    accuracy.store_accuracy(path, tiny["one"].record)
    columns2, aux2, after = schema.read_grid(path)
    assert after["data_checksum"] == before["data_checksum"]
    assert all(np.array_equal(columns[k], columns2[k]) for k in schema.DATA_COLUMNS)
    assert {k: v for k, v in after.items() if k != "accuracy"} == before
    assert after["accuracy"] == json.loads(json.dumps(tiny["one"].record))
    assert accuracy.stored_accuracy(after) == after["accuracy"]
    assert not [f for f in os.listdir(tmp_path) if ".tmp-" in f]
    with pytest.raises(InputError, match="describe its data"):
        schema.rewrite_metadata(path, {"data_checksum": "0" * 64})
    with pytest.raises(schema.GridFileError, match="not the 000000000000"):
        accuracy.store_accuracy(path, {**tiny["one"].record, "data_checksum": "0" * 64})
    # a record measured on other data is not shown as the grid's accuracy
    assert accuracy.stored_accuracy({**after, "data_checksum": "f" * 64}) is None


def test_measure_refuses_bad_counts(tiny):
    for bad in (0, -3, 2.5):
        with pytest.raises(InputError, match="number of points must be a whole number >= 1"):
            accuracy.measure_accuracy(tiny["grid"], bad)
    with pytest.raises(InputError, match="workers must be a whole number >= 1"):
        accuracy.measure_accuracy(tiny["grid"], 2, workers=0)


def test_grids_validate_stores_what_grids_list_shows(tiny, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(registry.CACHE_ENV, str(tmp_path / "cache"))
    registry.register("tiny", tiny["config"], "test grid")
    target = registry.get("tiny").path
    os.makedirs(os.path.dirname(target))
    shutil.copyfile(tiny["path"], target)
    assert main(["grids", "list"]) == 0
    listing = capsys.readouterr().out
    assert "accuracy not measured" in listing.split("tiny ")[1]
    assert main(["grids", "validate", "tiny", "--points", str(N), "--seed", "3", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    record = tiny["one"].record
    assert "SNR_tot > 8" in out and f"{100 * record['snr_tot']['p95']:.2f} %" in out
    assert "worst SNR_tot: M=" in out and "data checksum unchanged" in out
    stored = schema.read_grid(target)[2]
    assert stored["accuracy"] == json.loads(json.dumps(record))  # the same sample and numbers as the library's
    assert stored["data_checksum"] == record["data_checksum"]
    assert main(["grids", "list"]) == 0
    line = accuracy.summary_line(stored["accuracy"])
    assert line in capsys.readouterr().out and f"accuracy ({N} pts, seed 3): SNR_tot p95" in line


def test_grids_validate_errors_are_one_line(tiny, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(registry.CACHE_ENV, str(tmp_path / "cache"))
    cases = ((["nope"], "unknown grid name 'nope'"),
             ([str(tmp_path / "missing.parquet")], "no grid file at"),
             ([tiny["path"], "--points", "0"], "--points 0: the accuracy needs at least 1 point"),
             ([tiny["path"], "--workers", "0"], "--workers 0: give at least 1"))
    for argv, message in cases:
        assert main(["grids", "validate", *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
    assert main(["build-grid", "--out", str(tmp_path / "g.parquet"), "--validate", "0"]) == 2
    assert "--validate 0" in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "g.parquet.parts")


def test_validate_grid_is_grids_validate_and_names_its_parameters(tiny, capsys):
    """``mf.validate_grid`` prints what ``memforecast grids validate --no-store`` prints and stores nothing;
    its errors name the parameters, not the command line's flags."""
    import re

    import memforecast as mf

    before = open(tiny["path"], "rb").read()
    argv = ["grids", "validate", tiny["path"], "--points", str(N), "--seed", "3", "--workers", "1", "--no-store"]
    assert main(argv) == 0
    cli = capsys.readouterr().out
    result = mf.validate_grid(tiny["path"], points=N, seed=3, workers=1, store=False)
    seconds = re.compile(r"measured in \d+ s")  # the wall time, the one line that may differ
    assert seconds.sub("", result.text()) + "\n" == seconds.sub("", cli)
    assert result.stored is None and open(tiny["path"], "rb").read() == before
    for name in ("snr_tot", "snr_mem", "passed"):
        assert result.to_dict()[name] == tiny["one"].record[name]
    assert len(result.table) == N and {"mass_msun", "distance_mpc", "snr_tot_rel_error"} <= set(result.table)
    for options, message in ((dict(points=0), "`points=0`: the accuracy needs at least 1 point"),
                             (dict(workers=0), "`workers=0`: give at least 1")):
        with pytest.raises(InputError, match=message) as error:
            mf.validate_grid(tiny["path"], **options)
        assert "--" not in str(error.value) and error.value.parameter == next(iter(options))
