"""The command line: JSON output, one-line errors naming the value, grid lookups that refuse what they cannot honour."""

import json
import os

import pytest
from conftest import needs

from memforecast.cli import create_parser, main

BASE = ["snr", "--mass", "1e6", "--q", "1.5", "--chi1", "0.4", "--chi2", "0.4", "--distance", "1e4",
        "--inclination", "1.047", "--phase", "1", "--psi", "0", "--ra", "0.74", "--dec", "0.29"]
SHIPPED = os.path.join(os.path.dirname(__file__), "..", "grids", "default.parquet")
shipped_grid = pytest.mark.skipif(not os.path.isfile(SHIPPED), reason="no shipped grid in this checkout")


def one_line_error(capsys):
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


@needs("pyseobnr", "lisaorbits")
def test_snr_json(capsys):
    assert main(BASE + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("snr_tot", "snr_mem", "log10_bayes_factor"):
        assert key in out
    assert out["snr_tot"] > out["snr_mem"] > 0
    assert out["model"] == "SEOBNRv5HM"


@needs("lalsimulation", "lisaorbits")
def test_snr_text_output(capsys):
    assert main(BASE + ["--modes", "22", "--waveform", "IMRPhenomTHM"]) == 0
    out = capsys.readouterr().out
    assert "SNR_tot" in out and "SNR_mem" in out and "IMRPhenomTHM" in out


@pytest.mark.parametrize(
    "flag,value,needle",
    [("--q", "0.5", "--q 0.5"), ("--mass", "-1", "--mass -1"), ("--mass", "0", "--mass 0"),
     ("--chi1", "1.5", "--chi1 1.5"), ("--chi2", "-1.01", "--chi2 -1.01"), ("--waveform", "EOB", "'EOB'"),
     ("--modes", "33", "'33'"), ("--distance", "0", "--distance 0"), ("--inclination", "10", "--inclination 10"),
     ("--dec", "2", "--dec 2")],
)
@pytest.mark.parametrize("grid", [[], ["--grid"]], ids=["direct", "grid"])
def test_bad_values_exit_2_with_one_line_on_both_paths(capsys, flag, value, needle, grid):
    """The direct path and the grid lookup check a binary with the same rules and the same message."""
    if grid and not os.path.isfile(SHIPPED):
        pytest.skip("no shipped grid in this checkout")
    argv = list(BASE)
    if flag in argv:
        argv[argv.index(flag) + 1] = value
    else:
        argv += [flag, value]
    assert main(argv + grid) == 2
    assert needle in one_line_error(capsys)


@shipped_grid
@pytest.mark.parametrize("option,needle", [
    (["--waveform", "IMRPhenomTHM"], "--waveform IMRPhenomTHM, but the grid has model SEOBNRv5HM"),
    (["--galactic"], "--galactic, but the grid has no Galactic confusion noise"),
    (["--years", "2"], "--years 2 sets the Galactic confusion noise, but the grid has none"),
    (["--modes", "22"], "--modes 22, but the grid has modes all"),
    (["--memory-terms", "22"], "--memory-terms 22, but the grid has memory terms all"),
    (["--tdi", "1.5"], "--tdi 1.5, but the grid has TDI 2.0"),
    (["--tdi", "3.0"], "--tdi '3.0': unknown TDI generation"),
    (["--n-cycles", "5"], "--n-cycles 5, but the grid has a segment of n_cycles = 10"),
    (["--f-start", "1e-4"], "--f-start 0.0001, but the grid's segment is the 10-cycle one"),
])
def test_snr_grid_refuses_options_it_cannot_honour(capsys, option, needle):
    assert main(BASE + ["--grid"] + option) == 2
    assert needle in one_line_error(capsys)
    # the grid's own values are accepted
    assert main(BASE + ["--grid", "--waveform", "SEOBNRv5HM", "--modes", "all", "--tdi", "2.0"]) == 0


def test_galactic_convention_contradictions_are_named():
    """--galactic-convention against a grid's metadata: none, the other one, or a file without the field
    (read as the one-channel projection it was built with)."""
    import argparse

    from memforecast.cli import PHYSICS_FLAGS
    from memforecast.commands import grid_contradictions

    meta = {"waveform": {"model": "SEOBNRv5HM", "modes": "all", "memory_terms": "all"},
            "noise": {"tdi": "2.0", "galactic": True, "observation_years": 4.0, "galactic_convention": "tn-6link"},
            "build": {"config": {"n_cycles": 10.0}}}

    def found(meta, convention):
        return grid_contradictions(meta, {"galactic_convention": convention}, PHYSICS_FLAGS)

    assert found(meta, "tn-6link") == []
    assert found(meta, "one-channel") == [
        "--galactic-convention one-channel, but the grid's confusion noise is in the tn-6link convention"]
    old = {**meta, "noise": {k: v for k, v in meta["noise"].items() if k != "galactic_convention"}}
    assert found(old, "one-channel") == []
    assert "tn-6link, but the grid's confusion noise is in the one-channel convention (a grid file without the " \
           "field" in found(old, "tn-6link")[0]
    none = {**meta, "noise": {"tdi": "2.0", "galactic": False, "observation_years": 4.0}}
    assert "sets the Galactic confusion noise, but the grid has none" in found(none, "one-channel")[0]


def test_no_command_prints_help(capsys):
    assert main([]) == 0
    assert "snr" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["forecast", "thresholds", "report", "snr", "waterfall", "build-grid"])
def test_help_has_no_literal_double_percent(capsys, command):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    out = capsys.readouterr().out
    assert "%%" not in out
    if command in ("forecast", "thresholds"):
        assert "97.5 %" in out or "16 %" in out


@needs("pyseobnr", "lisaorbits")
@pytest.mark.stored_values
@shipped_grid
def test_snr_from_the_shipped_grid_agrees_with_direct(capsys):
    assert main(BASE + ["--json"]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert main(BASE + ["--json", "--grid"]) == 0
    looked_up = json.loads(capsys.readouterr().out)
    assert looked_up["snr_tot"] == pytest.approx(direct["snr_tot"], rel=0.03)
    assert looked_up["snr_mem"] == pytest.approx(direct["snr_mem"], rel=0.03)
    assert len(looked_up["grid_checksum"]) == 64


@shipped_grid
def test_snr_grid_outside_range_is_an_error(capsys):
    argv = list(BASE)
    argv[argv.index("--q") + 1] = "30"
    assert main(argv + ["--grid"]) == 2
    error = one_line_error(capsys)
    assert ", q=30, " in error and "lies outside the grid on q" in error


def test_snr_grid_refuses_a_corrupt_grid_file(capsys, tmp_path):
    bad = tmp_path / "not-a-grid.parquet"
    bad.write_bytes(b"PAR1 nothing")
    assert main(BASE + ["--grid", str(bad)]) == 2
    assert "not a readable Parquet file" in one_line_error(capsys)


def test_input_errors_are_one_line_and_verbose_adds_the_traceback(capsys, tmp_path):
    missing = str(tmp_path / "nothing.parquet")
    assert main(["snr", "--grid", missing]) == 2
    assert "no grid file at" in one_line_error(capsys)
    assert main(["-v", "snr", "--grid", missing]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("memforecast snr: error: no grid file")


def test_a_bug_is_not_turned_into_a_user_message(monkeypatch):
    """Only InputError is bad input; any other exception (here a ValueError from inside) keeps its traceback."""
    import memforecast.report.tables as tables

    def broken(*args, **kwargs):
        raise ValueError("internal inconsistency")

    monkeypatch.setattr(tables, "threshold_frame", broken)
    with pytest.raises(ValueError, match="internal inconsistency"):
        main(["thresholds", "--json"])


def test_build_grid_axis_options_resample_the_configured_ranges():
    from memforecast.commands import grid_config

    mass, q, chi1, chi2 = grid_config(mass_points=9, q_points=4, chi_points=3).axes()
    assert mass.size == 9 and mass[0] == 4.0 and mass[-1] == 8.0
    assert q.size == 4 and q[0] == 1.0 and q[-1] == pytest.approx(10.0)
    assert q[1] / q[0] == pytest.approx(q[3] / q[2])                          # log-spaced
    assert chi1.tolist() == pytest.approx([-0.99, 0.0, 0.99]) and chi2.tolist() == pytest.approx([-0.99, 0.0, 0.99])
    unchanged = grid_config().axes()
    from memforecast.grid.build import DEFAULT_LOG10_MASS, DEFAULT_Q
    assert unchanged[0].tolist() == list(DEFAULT_LOG10_MASS) and unchanged[1].tolist() == pytest.approx(list(DEFAULT_Q))


def test_grid_config_errors_name_the_parameter_and_a_given_config_is_copied(tmp_path):
    import memforecast as mf

    for options, message, parameter in (
            (dict(q_points=1), "`q_points=1`: an axis needs at least 2 points", ("q_points",)),
            (dict(config=tmp_path / "missing.toml"), "`config=.*missing.toml`: ", ("config",)),
            (dict(noise_budget="nonsense"), "unknown noise budget 'nonsense'", ("noise_budget",))):
        with pytest.raises(mf.InputError, match=message) as error:
            mf.grid_config(**options)
        assert "--" not in str(error.value) and error.value.parameters == parameter
    base = mf.grid_config(q_points=3)
    narrow = mf.grid_config(base, modes="22", chi_points=2)
    assert base.modes == "all" and narrow.modes == "22" and narrow.q == base.q
    assert narrow.axes()[2].tolist() == [-0.99, 0.99] and base.axes()[2].size > 2


def test_build_grid_refuses_an_axis_of_one_point(capsys):
    assert main(["build-grid", "--q-points", "1", "--out", "never.parquet"]) == 2
    assert "--q-points 1: an axis needs at least 2 points" in one_line_error(capsys)
    assert not os.path.exists("never.parquet")


@shipped_grid
@pytest.mark.filterwarnings("error::RuntimeWarning")  # the forecast needs no blanket filter: it emits none
def test_forecast_reads_an_ldc_model_whole_and_prints_swaps_and_the_shared_file_warning(capsys, tmp_path):
    import numpy as np
    from test_catalogs import write_ldc_model

    counts = [7, 3, 0, 5, 9, 1, 4, 6, 2, 8]
    truths = write_ldc_model(tmp_path / "ldc" / "my-model", np.random.default_rng(9), counts, gzip_years=(4,))
    n_swapped = sum(t["swapped"] for t in truths.values())
    argv = ["forecast", "--catalog", str(tmp_path / "ldc"), "--universes", "50", "--years", "6", "--no-progress",
            "--out", str(tmp_path / "out")]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "my-model: 45 events in 10 files" in captured.out
    assert f"m1 < m2 swapped in {n_swapped}" in captured.out and n_swapped > 0
    assert "a 6-year universe draws 6 of its 10 1-year files, so any two universes share at least 2" in captured.err
    record = json.loads((tmp_path / "out" / "forecast.json").read_text())
    assert record["options"]["catalog"] == str(tmp_path / "ldc")


@shipped_grid
@pytest.mark.parametrize("content,needle", [
    ("z m1 m2 chi1z chi2z\n1 2e5 x 0.1 0.2\n", r"y.dat: line 2, column 3 ('m2', used as m2): 'x' is not a number"),
    ("z m1 chi1z chi2z\n1 2e5 0.1 0.2\n", "y.dat: missing column(s) ['m2']"),
    ("z m1 m2 chi1z chi2z\n1 2e5 1e5 0.1\n", "y.dat: line 2 has 4 columns, the header (line 1) has 5"),
])
def test_forecast_bad_catalogues_give_one_line_naming_file_line_and_column(capsys, tmp_path, content, needle):
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "y.dat").write_text(content)
    assert main(["forecast", "--catalog", str(tmp_path / "m"), "--years", "1", "--universes", "2",
                 "--no-progress", "--out", str(tmp_path / "out")]) == 2
    assert needle in one_line_error(capsys)


@shipped_grid
def test_forecast_strict_names_the_line_and_a_string_parquet_column_is_named(capsys, tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "y.dat").write_text("# z m1 m2 chi1z chi2z\n1 2e5 1e5 0.1 0.2\n1 2e5 1e5 1.5 0.2\n")
    base = ["forecast", "--catalog", str(tmp_path / "m"), "--years", "1", "--universes", "2", "--no-progress",
            "--out", str(tmp_path / "out")]
    assert main(base) == 0
    assert "dropped 1" in capsys.readouterr().out
    assert main(base + ["--strict"]) == 2
    assert "y.dat: line 3 fails the check 'spin_above_1'" in one_line_error(capsys)
    (tmp_path / "m" / "y.dat").unlink()
    pq.write_table(pa.table({"z": ["1"], "m1": [2e5], "m2": [1e5], "chi1z": [0.1], "chi2z": [0.1]}),
                   str(tmp_path / "m" / "y.parquet"))
    assert main(base) == 2
    assert "y.parquet: column 'z' (used as z) has type string" in one_line_error(capsys)


def test_package_warnings_print_as_one_line_and_others_keep_their_form(monkeypatch, capsys):
    import warnings

    from memforecast import cli
    from memforecast.cli import studies
    from memforecast.errors import MemforecastWarning

    def run(args):
        warnings.warn("the grid's Galactic confusion noise is for 4 years", MemforecastWarning)
        warnings.warn("a third-party deprecation", DeprecationWarning)
        return 0

    monkeypatch.setattr(studies, "_run_thresholds", run)  # where the parser finds it
    with pytest.warns(DeprecationWarning, match="third-party") as others:
        assert cli.main(["thresholds"]) == 0
    err = capsys.readouterr().err
    assert err == "memforecast thresholds: warning: the grid's Galactic confusion noise is for 4 years\n"
    assert [w.category for w in others] == [DeprecationWarning]  # passed on as it came, not reworded
    assert warnings.showwarning is not None and warnings.showwarning.__name__ != "show_package_warning"


def test_threads_below_one_is_one_line_from_the_one_check(capsys):
    from memforecast.errors import InputError
    from memforecast.grid import set_threads

    assert main(["forecast", "--threads", "0", "--universes", "5", "--no-progress"]) == 2
    assert capsys.readouterr().err == "memforecast forecast: error: --threads must be >= 1, got 0\n"
    with pytest.raises(InputError, match="^`threads` must be >= 1"):
        set_threads(-1)


# -- every value checked before any work (issue 20) ------------------------------------------------

@pytest.mark.parametrize("argv, needle", [
    (["--seed", "-1"], "--seed -1: a seed is a whole number, 0 <= seed < 2**128"),
    (["--seed", str(2 ** 128)], f"--seed {2 ** 128}: a seed is a whole number"),
    (["--universes", "0"], "--universes 0: give 1 to 10,000,000 universes"),
    (["--universes", str(10 ** 8)], "--universes 100000000: give 1 to 10,000,000"),
    (["--years", "0"], "--years 0: give whole mission years from 1 to 100"),
    (["--years", "4", "101"], "--years 101: give whole mission years from 1 to 100"),
])
@pytest.mark.parametrize("command", ["forecast", "report"])
def test_population_values_are_refused_up_front_in_one_line(capsys, tmp_path, command, argv, needle):
    out = tmp_path / "out"
    assert main([command, *argv, "--out", str(out)] + (["--no-progress"] if command == "forecast" else [])) == 2
    err = one_line_error(capsys)
    assert err.startswith(f"memforecast {command}: error: ") and needle in err, err
    assert sorted(os.listdir(tmp_path)) == []  # nothing created, not even a staging directory


def test_seed_range_is_the_same_for_every_command(capsys, tmp_path):
    for argv in (["bf-noise", "--seed", "-1"], ["precision", "--model", "heavy-short-sn", "--seed", "-1"],
                 ["synth-catalogs", "--seed", "-1"]):
        assert main(argv + ["--out", str(tmp_path / "out")]) == 2
        assert "--seed -1: a seed is a whole number, 0 <= seed < 2**128" in one_line_error(capsys)
    assert not os.path.exists(tmp_path / "out")


def test_a_huge_run_is_refused_for_memory_with_its_estimate_and_the_fix(capsys, tmp_path):
    from memforecast.population.forecast import available_memory_bytes

    if available_memory_bytes() is None:
        pytest.skip("no MemAvailable here")
    assert main(["forecast", "--universes", "10000000", "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = one_line_error(capsys)
    assert "GB of memory and" in err and "are available; give fewer --universes (about" in err, err
    assert not os.path.exists(tmp_path / "out")
    # the suggested count fits: the estimate is linear in the universes
    suggested = int(err.split("(about ")[1].split(")")[0])
    import memforecast as mf

    assert mf.estimate_forecast(years=[4], universes=suggested)["memory_bytes"] < available_memory_bytes()
    from memforecast.commands.forecast import UNIVERSES_RANGE

    larger = min(2 * suggested, UNIVERSES_RANGE[1])  # twice as many, or the most the range allows (refused above)
    assert mf.estimate_forecast(years=[4], universes=larger)["memory_bytes"] > 0.8 * available_memory_bytes()


def test_a_long_run_is_announced_with_its_estimate(capsys, tmp_path, monkeypatch):
    from memforecast.cli import population

    monkeypatch.setattr(population, "LONG_RUN_SECONDS", 0.0)  # every run is "long": the warning's text and place
    assert main(["forecast", "--model", "heavy-short-sn", "--universes", "5", "--out", str(tmp_path / "o"),
                 "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "memforecast forecast: warning: " in err and "event draws over 1 model(s) x 1 duration(s) x 5 universes (31,435 catalogue events): " \
        "expect about" in err, err


@pytest.mark.parametrize("make", ["file", "foreign"])
def test_out_that_is_a_file_or_holds_other_files_is_refused_before_any_work(capsys, tmp_path, make):
    out = tmp_path / "out"
    if make == "file":
        out.write_text("mine")
    else:
        out.mkdir()
        (out / "notes.txt").write_text("mine")
    argv = ["forecast", "--catalog", str(tmp_path / "no-such-catalogue"), "--out", str(out), "--no-progress"]
    assert main(argv) == 2
    err = one_line_error(capsys)  # the --out error, not the catalogue's: before any work
    assert (f"--out {out} is an existing file, not a directory" if make == "file"
            else f"--out {out} holds files that memforecast forecast does not write (notes.txt)") in err, err
    assert (out.read_text() if make == "file" else (out / "notes.txt").read_text()) == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_seed_beyond_int64_runs_through_and_is_written_everywhere(capsys, tmp_path):
    """2**70 used to fail with OverflowError when pyarrow wrote the seed column, after the figures."""
    import pandas as pd

    seed = 2 ** 70
    out = tmp_path / "out"
    assert main(["forecast", "--model", "heavy-short-sn", "--universes", "5", "--seed", str(seed),
                 "--out", str(out), "--no-progress"]) == 0
    record = json.loads((out / "forecast.json").read_text())
    assert record["options"]["seed"] == seed
    assert pd.read_csv(out / "forecast.csv")["seed"].astype(str).tolist() == [str(seed)]
    assert pd.read_parquet(out / "forecast.parquet")["seed"].tolist() == [str(seed)]
    assert set(record["outputs"]) == set(os.listdir(out)) - {"forecast.json"}


def test_forecast_json_records_each_models_stream_key_and_that_the_name_is_an_input(tmp_path):
    import shutil
    import zlib

    from memforecast.population.catalogs import default_catalog_root

    src = os.path.join(default_catalog_root(), "heavy-short-sn")
    for name in ("modelA", "modelB"):
        shutil.copytree(src, tmp_path / "cat" / name)
    out = tmp_path / "out"
    assert main(["forecast", "--catalog", str(tmp_path / "cat"), "--universes", "20", "--years", "4", "10",
                 "--out", str(out), "--no-progress"]) == 0
    record = json.loads((out / "forecast.json").read_text())
    streams = record["random_streams"]
    assert "crc32(model name)" in streams["rule"] and "renaming a model changes its draws" in streams["rule"]
    assert streams["spawn_keys"] == {n: {str(t): [zlib.crc32(n.encode()), t] for t in (4, 10)}
                                     for n in ("modelA", "modelB")}
    import pandas as pd

    per_universe = pd.read_parquet(out / "universes.parquet")
    a, b = (per_universe[(per_universe.model == n) & (per_universe.years == 4)] for n in ("modelA", "modelB"))
    assert not (a["max_snr_mem"].to_numpy() == b["max_snr_mem"].to_numpy()).all()  # same files, other names


def test_build_grid_over_an_earlier_builds_parts_says_once_how_to_resume(tmp_path, capsys):
    config = tmp_path / "tiny.toml"
    config.write_text('log10_mass = [5.0, 6.0]\nq = [1.0, 2.0]\nchi1z = [0.0, 0.5]\nchi2z = [0.0, 0.5]\n')
    out = tmp_path / "g.parquet"
    (tmp_path / "g.parquet.parts").mkdir()
    (tmp_path / "g.parquet.parts" / "part-00000.parquet").write_bytes(b"")
    assert main(["build-grid", "--config", str(config), "--out", str(out)]) == 2
    err = one_line_error(capsys)
    assert "holds 1 parts of an earlier build" in err and err.count("--resume") == 1
    assert not out.exists()
