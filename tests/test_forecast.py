"""memforecast forecast end to end: outputs, reproducibility, errors, and the presets' calibration."""

import json
import os
import shutil

import numpy as np
import pandas as pd
import pytest

from memforecast.population.catalogs import default_catalog_root, load_models
from memforecast.population.catalogs.synthetic import PAPER_POPULATION_TABLE, PAPER_TABLE_YEARS
from memforecast.cli import main
from memforecast.population.forecast import run_forecasts
from memforecast.grid import load_grid
from memforecast.runtime.provenance import platform_fingerprint

COMPARED = ("forecast.csv", "forecast.parquet", "forecast.tex", "p_max_snr_mem.csv", "universes.parquet",
            "forecast.json")


@pytest.fixture(scope="module")
def small_catalog(tmp_path_factory):
    """Two shipped presets, 10 files each."""
    root = tmp_path_factory.mktemp("cat")
    for name in ("heavy-delays-sn", "light-short-nosn"):
        os.makedirs(root / name)
        for year in range(10):
            f = f"year_{year:03d}.parquet"
            shutil.copy(os.path.join(default_catalog_root(), name, f), root / name / f)
    return str(root)


def run_cli(tmp_path, catalog, *extra, out="out"):
    argv = ["forecast", "--catalog", catalog, "--universes", "120", "--years", "2", "4", "--orderings", "50",
            "--out", str(tmp_path / out), "--no-progress", *extra]
    return main(argv)


@pytest.mark.stored_values
def test_forecast_writes_every_output_and_reproduces_them_byte_for_byte(tmp_path, small_catalog, capsys):
    assert run_cli(tmp_path, small_catalog, out="a") == 0
    text = capsys.readouterr().out
    assert "SYNTHETIC" in text and "heavy-delays-sn (synthetic)" in text and "time per stage" in text
    assert run_cli(tmp_path, small_catalog, "--threads", "1", out="b") == 0  # one lookup thread: same bytes
    for name in COMPARED:
        a, b = (tmp_path / d / name for d in ("a", "b"))
        assert a.read_bytes() == b.read_bytes(), name
    for name in ("mem_counts_2yr.png", "mem_counts_4yr.pdf", "p_max_snr_mem.png", "p_max_snr_mem.pdf"):
        assert (tmp_path / "a" / name).stat().st_size > 5000
    record = json.loads((tmp_path / "a" / "forecast.json").read_text())
    assert record["grid"]["data_checksum"] == load_grid().checksum
    assert record["options"]["seed"] == 0 and record["options"]["years"] == [2, 4]
    assert len(record["models"]["heavy-delays-sn"]["files"]) == 10
    for name in COMPARED[:-1]:
        assert name in record["outputs"]
    assert "time" not in (tmp_path / "a" / "forecast.json").read_text()
    # what decides the bits (docs/reproducibility.md §1): this process's instruction set and versions
    assert record["platform"] == platform_fingerprint()
    assert {"numpy", "scipy", "numba", "llvmlite"} <= set(record["platform"]["versions"])
    # another seed changes the numbers
    assert run_cli(tmp_path, small_catalog, "--seed", "1", out="c") == 0
    c = json.loads((tmp_path / "c" / "forecast.json").read_text())
    assert c["data_checksum"] != record["data_checksum"]


def test_tables_agree_with_the_per_universe_values(tmp_path, small_catalog):
    assert run_cli(tmp_path, small_catalog, "--model", "heavy-delays-sn") == 0
    summary = pd.read_csv(tmp_path / "out" / "forecast.csv")
    per = pd.read_parquet(tmp_path / "out" / "universes.parquet")
    assert set(summary["model"]) == {"heavy-delays-sn"} and sorted(summary["years"]) == [2, 4]
    for _, row in summary.iterrows():
        u = per[(per.model == row.model) & (per.years == row.years)]
        assert len(u) == 120
        for key in ("n_detected", "n_snr_mem_gt_3", "n_snr_mem_gt_5"):
            np.testing.assert_allclose([row[f"{key}_median"], row[f"{key}_lo"], row[f"{key}_hi"]],
                                       np.quantile(u[key], [0.5, 0.025, 0.975]), rtol=1e-5)
        assert row["p_max_snr_mem_gt_5"] == pytest.approx(np.mean(u["max_snr_mem"] > 5))
        assert row["events_dropped"] == sum(row[c] for c in summary.columns
                                            if c.startswith("dropped_") and c != "dropped_fraction")
    # twice the mission, about twice the detections
    med = summary.set_index("years")["n_detected_median"]
    assert 1.6 < med[4] / med[2] < 2.4


def test_more_years_than_files_is_refused(tmp_path, small_catalog, capsys):
    assert main(["forecast", "--catalog", small_catalog, "--years", "11", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "11-year forecast" in err and "heavy-delays-sn has 10" in err


def test_bad_catalogue_is_refused_with_the_fix(tmp_path, capsys):
    os.makedirs(tmp_path / "m")
    for year in range(4):
        (tmp_path / "m" / f"{year}.txt").write_text("1.0 2e5 1e5 0.1 0.1 0 0\n")
    assert main(["forecast", "--catalog", str(tmp_path / "m"), "--out", str(tmp_path / "o")]) == 2
    assert "--columns" in capsys.readouterr().err
    assert main(["forecast", "--catalog", str(tmp_path / "m"), "--universes", "20", "--no-progress",
                 "--columns", "z=0,m1=1,m2=2,a1=3,a2=4,thS1=5,thS2=6", "--out", str(tmp_path / "o")]) == 0
    assert main(["forecast", "--model", "nope", "--out", str(tmp_path / "o")]) == 2
    assert "no model ['nope']" in capsys.readouterr().err


def test_bf_noise_models_change_only_the_bayes_factor_column(tmp_path, small_catalog):
    for noise in ("mean", "gaussian", "paper"):
        assert run_cli(tmp_path, small_catalog, "--bf-noise", noise, "--model", "heavy-delays-sn", out=noise) == 0
    frames = {n: pd.read_csv(tmp_path / n / "forecast.csv") for n in ("mean", "gaussian", "paper")}
    for n in ("gaussian", "paper"):
        pd.testing.assert_series_equal(frames[n]["n_detected_median"], frames["mean"]["n_detected_median"])
        assert not frames[n]["bf_events_median"].equals(frames["mean"]["bf_events_median"])


@pytest.mark.stored_values
def test_presets_reproduce_the_paper_population_table():
    """The fit (catalogs/README.md): with the shipped grid and the default forecast (4 years, 1000
    universes, seed 0), every preset's medians of detected (SNR_tot > 8), SNR_mem > 3 and SNR_mem > 5
    lie within 15 % or 1 event (whichever is larger) of the paper's population table, every
    P(max SNR_mem > x) within 0.1 of its max-SNR table, and the short-delay curves keep the paper's
    order against the delayed ones; the presets were fitted on the shipped grid."""
    from memforecast.population.catalogs import synthetic

    grid = load_grid()
    assert synthetic.CALIBRATION["grid"] == grid.checksum[:12], "refit the presets on this grid (catalogs/README.md)"
    run = run_forecasts(load_models(), grid, (PAPER_TABLE_YEARS,), 1000, seed=0)
    assert sorted(r.model.name for r in run.results) == sorted(PAPER_POPULATION_TABLE)
    fraction, events = synthetic.COUNT_TOLERANCE
    off, p = [], {}
    for r in run.results:
        for key, (median, _, _) in PAPER_POPULATION_TABLE[r.model.name].items():
            ours = r.summary[f"{key}_median"]
            if abs(ours - median) > max(fraction * median, events):
                off.append((r.model.name, key, ours, median))
        p[r.model.name] = {x: r.summary[f"p_max_snr_mem_gt_{x}"] for x in synthetic.PAPER_MAX_SNR_LEVELS}
        for x, paper in synthetic.PAPER_MAX_SNR_TABLE[r.model.name].items():
            if abs(p[r.model.name][x] - paper) > synthetic.MAX_SNR_TOLERANCE:
                off.append((r.model.name, x, p[r.model.name][x], paper))
    off += [("order", *v) for v in synthetic.max_snr_order_violations(p)]
    assert not off, off


def test_forecast_needs_no_waveform_orbit_or_dask_package(tmp_path, small_catalog):
    import subprocess
    import sys

    code = (
        "import sys; from memforecast.cli import main; "
        f"assert main(['forecast', '--catalog', {small_catalog!r}, '--universes', '20', '--no-progress', "
        f"'--out', {str(tmp_path / 'o')!r}]) == 0; "
        "bad = [m for m in ('pyseobnr', 'lal', 'lalsimulation', 'gwsurrogate', 'lisaorbits', 'lisagwresponse', "
        "'pytdi', 'dask', 'gwmemory') if m in sys.modules]; assert not bad, bad"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr


def test_changing_a_threshold_in_the_statistics_table_changes_every_output(tmp_path, small_catalog, monkeypatch,
                                                                            capsys):
    """One edit of stats.STATISTICS reaches the counter, the CSV/Parquet/LaTeX/text/Markdown tables and the figures."""
    import dataclasses

    from memforecast.population import stats
    from memforecast.report import tables

    assert run_cli(tmp_path, small_catalog, "--model", "heavy-delays-sn", out="default") == 0
    changed = dataclasses.replace(stats.STATISTICS, detection=stats.detection_count(100.0),
                                  memory=(stats.memory_count(3.0), stats.memory_count(4.0)),
                                  bayes_factor=stats.bayes_factor_events(3.0), orphan=stats.orphan_count(4.0, 6.0))
    monkeypatch.setattr(stats, "STATISTICS", changed)
    capsys.readouterr()
    assert run_cli(tmp_path, small_catalog, "--model", "heavy-delays-sn", out="changed") == 0
    text = capsys.readouterr().out
    default, out = tmp_path / "default", tmp_path / "changed"
    summary = pd.read_csv(out / "forecast.csv")
    per, per_default = (pd.read_parquet(d / "universes.parquet") for d in (out, default))
    assert "n_snr_mem_gt_4_median" in summary and "n_snr_mem_gt_5_median" not in summary
    assert "n_snr_mem_gt_4" in per and "n_snr_mem_gt_5" not in per
    # the same draws (same seed) counted with the new cuts
    np.testing.assert_array_equal(per["n_snr_mem_gt_3"], per_default["n_snr_mem_gt_3"])
    assert np.all(per_default["n_snr_mem_gt_5"] <= per["n_snr_mem_gt_4"])
    assert np.all(per["n_snr_mem_gt_4"] <= per["n_snr_mem_gt_3"])
    assert np.all(per["n_detected"] <= per_default["n_detected"])
    assert (per["n_detected"] < per_default["n_detected"]).any()
    markdown = tables.markdown_population_table(summary)
    for table_text in (text, markdown):
        assert "detected (SNR_tot > 100)" in table_text and "SNR_mem > 4" in table_text
        assert "N_det for log10 B > 3" in table_text and "SNR_mem > 5" not in table_text
    latex = (out / "forecast.tex").read_text()
    assert r"$\rho_\mathrm{tot} > 100$" in latex and r"$\rho_\mathrm{mem} > 4$" in latex
    assert r"> 5$" not in latex and r"\log_{10}\mathcal{B} > 3$" in latex
    for name in ("mem_counts_2yr.png", "mem_counts_4yr.pdf"):
        assert (out / name).stat().st_size > 5000


def test_the_systematics_table_reads_its_columns_and_caption_from_the_statistics_table(monkeypatch):
    import dataclasses

    from memforecast.population import stats, systematics

    default_stems = [q.stem for q in systematics.quantities()]
    assert default_stems == ["detected", "mem_gt_3", "mem_gt_5", "n_det", f"p_max_gt_{systematics.P_MAX_LEVEL}",
                             "orphan"]
    changed = dataclasses.replace(stats.STATISTICS, detection=stats.detection_count(100.0),
                                  memory=(stats.memory_count(3.0), stats.memory_count(4.0)),
                                  bayes_factor=stats.bayes_factor_events(3.0), orphan=stats.orphan_count(4.0, 6.0))
    monkeypatch.setattr(stats, "STATISTICS", changed)
    keys = [q.summary_key for q in systematics.quantities()]
    assert keys == ["n_detected_median", "n_snr_mem_gt_3_median", "n_snr_mem_gt_4_median", "bf_events_median",
                    f"p_max_snr_mem_gt_{systematics.P_MAX_LEVEL}", "n_orphan_median"]
    caption = systematics.caption_template()
    assert "SNR_tot > 100" in caption and "SNR_mem > 3 and > 4" in caption and "log10 B > 3" in caption
    assert "orphan memories (SNR_mem > 4 with SNR_osc < 6)" in caption
    assert "> 5" not in caption


@pytest.mark.stored_values
def test_models_forecast_in_other_processes_give_the_serial_results():
    """run_forecasts with the models in forked processes: every per-universe value and summary is
    the serial run's, in the same order, and the progress callback sees every universe."""
    from memforecast.runtime import executors, parallel

    models = load_models()[:4]
    grid = load_grid()
    serial = run_forecasts(models, grid, (4,), 60, 3, executor=executors.SerialExecutor())
    class Seen(list):  # a tqdm-like object (docs/usage.md, "Progress")
        def update(self, n=1):
            self.append(n)

    seen = Seen()
    forked = run_forecasts(models, grid, (4,), 60, 3, executor=executors.ProcessExecutor(2), progress=seen)
    assert [r.model.name for r in forked.results] == [r.model.name for r in serial.results]
    for a, b in zip(serial.results, forked.results):
        assert a.summary == b.summary
        for key in a.per_universe:
            np.testing.assert_array_equal(a.per_universe[key], b.per_universe[key])
    assert sum(seen) == 60 * len(models)
    assert all(r.population.prepared is None for r in forked.results + serial.results)
    if parallel.can_fork():
        assert forked.timings["evaluate"] > 0
