"""Threshold tables, waterfall/detectability maps and the report bundle."""

import json
import math
import os

import numpy as np
import pytest

from memforecast.population import maps, stats
from memforecast.cli import main
from memforecast.grid import load_grid
from memforecast.report import tables
from memforecast.report.bundle import named_files


@pytest.fixture(scope="module")
def grid():
    return load_grid()


def thresholds_json(capsys, model, tmp_path):
    assert main(["thresholds", "--bf-noise", model, "--json", "--out", str(tmp_path)]) == 0
    return json.loads(capsys.readouterr().out)


def test_paper_thresholds_reproduce_table_III(capsys, tmp_path):
    out = thresholds_json(capsys, "paper", tmp_path)
    assert len(out["thresholds"]) == 6
    for row in out["thresholds"]:
        below, above = tables.PAPER_TABLE_III[(row["mass_msun"], int(row["criterion"][0]))]
        assert abs(row["no_detection_below"] - below) <= 0.02
        assert abs(row["always_detected_above"] - above) <= 0.02


def test_gaussian_thresholds_are_the_closed_form(capsys, tmp_path):
    """mean +- z sd = 2 with mean = s^2 / (2 ln 10), sd = s / ln 10:  s = -+z + sqrt(z^2 + 4 ln 10)."""
    out = thresholds_json(capsys, "gaussian", tmp_path)
    assert len(out["thresholds"]) == len(stats.THRESHOLD_MASSES_MSUN) * len(stats.THRESHOLD_SIGMAS) > 0
    assert len(out["amplitude_precision"]) == len(tables.PAPER_TABLE_IV) > 0
    for row in out["thresholds"]:
        z = int(row["criterion"][0])
        root = math.sqrt(z * z + 4 * math.log(10))
        assert row["no_detection_below"] == pytest.approx(root - z, abs=1e-9)
        assert row["always_detected_above"] == pytest.approx(root + z, abs=1e-9)
    # the precision table: the law's values, Table IV beside, differences within the quoted 1.4 %
    for row in out["amplitude_precision"]:
        assert row["snr_mem_law"] == pytest.approx((2.5 / row["precision"]) ** (1 / 1.1))
        assert abs(row["difference_percent"]) < 1.4
    assert "rounded" in out["note"]


def test_threshold_files_are_written(tmp_path, capsys):
    assert main(["thresholds", "--bf-noise", "paper", "--out", str(tmp_path)]) == 0
    for stem in ("thresholds_paper", "amplitude_precision"):
        for ext in ("md", "tex", "csv"):
            assert (tmp_path / f"{stem}.{ext}").stat().st_size > 100
    assert "\\begin{tabular}" in (tmp_path / "thresholds_paper.tex").read_text()
    assert "| 1e+06 | 1 sigma |" in capsys.readouterr().out


def test_waterfall_scales_as_one_over_distance_and_never_extrapolates(grid):
    near = maps.waterfall("q", grid, n_mass=9, n_y=5)
    far = maps.waterfall("q", grid, n_mass=9, n_y=5, fixed={"distance_mpc": 4e4})
    np.testing.assert_allclose(far.snr_mem, near.snr_mem / 4, rtol=1e-5)
    np.testing.assert_allclose(far.snr_tot, near.snr_tot / 4, rtol=1e-5)
    assert np.all(far.p_detect <= near.p_detect + 1e-12)  # quieter: less detectable
    z = maps.waterfall("redshift", grid, n_mass=9, n_y=7)
    outside = z.detector_mass_msun > 1e8 * (1 + 1e-9)
    assert outside.any() and z.n_outside == int(outside.sum())
    assert np.all(np.isnan(z.snr_mem[outside])) and np.all(np.isfinite(z.snr_mem[~outside]))
    # the memory SNR falls with redshift at fixed source-frame mass 1e6 (d_L grows faster than M(1+z) helps)
    column = z.snr_mem[:, np.argmin(abs(z.mass_msun - 1e6))]
    assert np.all(np.diff(column[np.isfinite(column)]) < 0)


def test_detectability_is_one_half_on_the_mean_threshold(grid):
    wmap = maps.waterfall("q", grid, n_mass=31, n_y=9, bf_noise="gaussian")
    for model in ("gaussian", "paper"):
        p = wmap.with_bf_noise(model).p_detect
        at_threshold = np.abs(wmap.snr_mem - math.sqrt(4 * math.log(10))) < 0.05
        assert at_threshold.any()
        np.testing.assert_allclose(p[at_threshold], 0.5, atol=0.03)
        assert np.all(p[wmap.snr_mem > 8] > 0.99) and np.all(p[wmap.snr_mem < 1] < 0.01)


def test_waterfall_cli_writes_figures_and_table(tmp_path, capsys):
    assert main(["waterfall", "--y", "q", "--quantity", "p_detect", "--bf-noise", "paper", "--points", "12", "8",
                 "--out", str(tmp_path)]) == 0
    stem = tmp_path / "waterfall_p_detect_mass_q_paper"
    for ext in ("png", "pdf"):
        assert (stem.with_suffix("." + ext)).stat().st_size > 10_000
    lines = stem.with_suffix(".csv").read_text().splitlines()
    assert len(lines) == 1 + 12 * 8 and "p_detect_paper" in lines[0]
    assert main(["waterfall", "--q", "0.5", "--out", str(tmp_path)]) == 2
    assert "--q 0.5" in capsys.readouterr().err


def test_grid_waterfall_agrees_with_the_direct_computation(grid):
    pytest.importorskip("pyseobnr")
    direct = maps.waterfall("q", direct=True, n_mass=3, n_y=2)
    looked_up = maps.waterfall("q", grid, n_mass=3, n_y=2)
    np.testing.assert_allclose(looked_up.snr_mem, direct.snr_mem, rtol=0.05)
    np.testing.assert_allclose(looked_up.snr_tot, direct.snr_tot, rtol=0.05)


def test_report_on_a_reduced_configuration_writes_every_file_it_names(tmp_path, capsys):
    catalog = tmp_path / "cat"
    from memforecast.population.catalogs import default_catalog_root
    import shutil

    for name in ("heavy-short-sn", "light-short-nosn"):
        shutil.copytree(os.path.join(default_catalog_root(), name), catalog / name)
    out = tmp_path / "report"
    argv = ["report", "--out", str(out), "--catalog", str(catalog), "--universes", "30", "--years", "2", "3",
            "--points", "10", "6", "--realizations", "200"]
    try:
        import pyseobnr  # noqa: F401
    except ImportError:
        argv.append("--no-noise-study")
    assert main(argv) == 0
    index = out / "index.md"
    names = named_files(str(index))
    assert len(names) >= 25
    for name in names:
        path = out / name
        assert path.is_file() and path.stat().st_size > 0, name
    text = index.read_text()
    for needle in ("## Population forecasts", "## Waterfalls", "## Detectability maps", "## Threshold and precision",
                   "synthetic", load_grid().checksum[:12], "seed 0"):
        assert needle in text
    # what the presets are fitted to comes from the calibration record, not from words of the report's own
    from memforecast.population.catalogs.synthetic import calibration_sentence

    assert f"**{calibration_sentence()}**" in text


def test_report_command_lines_are_built_from_options_and_parse_back():
    from memforecast.cli import create_parser
    from memforecast.report.bundle import command_line

    line = command_line("waterfall", y="redshift", quantity="p_detect", points=(61, 36), bf_noise="paper", grid=None,
                        direct=False)
    assert line == "`memforecast waterfall --y redshift --quantity p_detect --points 61 36 --bf-noise paper`"
    args = create_parser().parse_args(line.strip("`").split()[1:])
    assert (args.y, args.quantity, args.points, args.bf_noise) == ("redshift", "p_detect", [61, 36], "paper")
    line = command_line("forecast", years=[4, 10], universes=50, seed=3, bf_noise="mean", catalog="my models/x",
                        strict=True)
    args = create_parser().parse_args(line.strip("`").replace("my models/x", "my_models/x").split()[1:])
    assert (args.years, args.universes, args.seed, args.catalog, args.strict) == ([4, 10], 50, 3, "my_models/x", True)


def test_reference_binary_is_one_fact_read_by_cli_maps_and_report():
    import re

    from memforecast.cli import REFERENCE_POINT, create_parser
    from memforecast.physics.params import REFERENCE_BINARY
    from memforecast.report.bundle import reference_description

    text = reference_description()
    numbers = dict(re.findall(r"(\w+) = ([-\w.]+)", text))
    assert float(numbers["M"]) == REFERENCE_BINARY["mass_msun"] and float(numbers["q"]) == REFERENCE_BINARY["q"]
    assert float(numbers["d_L"]) == REFERENCE_BINARY["distance_mpc"] and float(numbers["dec"]) == REFERENCE_BINARY["dec"]
    assert "iota = pi/3" in text and "M = 1e6 Msun" in text and "d_L = 1e4 Mpc" in text
    assert REFERENCE_POINT["mass"] == REFERENCE_BINARY["mass_msun"] and REFERENCE_POINT["chi2"] == REFERENCE_BINARY["chi2z"]
    args = create_parser().parse_args(["snr"])
    assert (args.mass, args.q, args.inclination) == (1e6, 1.5, REFERENCE_BINARY["inclination"])
    with pytest.raises(TypeError):
        REFERENCE_BINARY["q"] = 2.0  # read-only: nobody changes the reference for everyone


def test_waterfall_silences_only_the_outside_grid_warning(grid):
    """Points off the grid are counted (n_outside) without a warning; any other warning reaches the caller."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        wmap = maps.waterfall("redshift", grid, n_mass=9, n_y=7)
    assert wmap.n_outside > 0

    class WarningGrid:
        checksum = grid.checksum

        @staticmethod
        def snr(*args, **kwargs):
            warnings.warn("something else", RuntimeWarning)
            return grid.snr(*args, **kwargs)

    with pytest.warns(RuntimeWarning, match="something else"):
        maps.waterfall("q", WarningGrid(), n_mass=4, n_y=3)


def test_report_commands_name_a_grid_other_than_the_shipped_one(grid, tmp_path):
    import shutil

    from memforecast.report.bundle import Index

    assert Index(str(tmp_path), grid).grid_option is None
    copy = tmp_path / "my_grid.parquet"
    shutil.copy(grid.path, copy)
    other = load_grid(str(copy))
    assert Index(str(tmp_path), other).grid_option == str(copy)


def test_the_index_forecast_command_redoes_the_report_forecast(tmp_path):
    """The forecast command printed in index.md, run as it is, writes the report's forecast table and records
    the same options in forecast.json (catalogue, models, strict, orderings, grid)."""
    import json
    import re
    import shlex

    import shutil

    from memforecast.population.catalogs import default_catalog_root

    catalog = tmp_path / "cat"
    shutil.copytree(os.path.join(default_catalog_root(), "heavy-delays-sn"), catalog / "heavy-delays-sn")
    out = tmp_path / "report"
    assert main(["report", "--out", str(out), "--catalog", str(catalog), "--strict", "--universes", "20",
                 "--years", "2", "--points", "4", "3", "--no-noise-study"]) == 0
    text = (out / "index.md").read_text()
    command = re.search(r"Made with `(memforecast forecast [^`]*)`", text).group(1)
    assert "--strict" in command and str(catalog) in command
    again = tmp_path / "again"
    assert main(shlex.split(command)[1:] + ["--out", str(again), "--no-progress"]) == 0
    assert (again / "forecast.csv").read_bytes() == (out / "forecast" / "forecast.csv").read_bytes()
    recorded, redone = (json.loads((d / "forecast.json").read_text()) for d in (out / "forecast", again))
    assert recorded["options"] == redone["options"]


def _one_model_catalog(tmp_path, name="heavy-delays-sn"):
    import shutil

    from memforecast.population.catalogs import default_catalog_root

    catalog = tmp_path / "cat"
    shutil.copytree(os.path.join(default_catalog_root(), name), catalog / name)
    return str(catalog)


def test_run_report_is_the_commands_forecast_and_waterfalls(tmp_path):
    """The bundle's forecast and maps are those of run_forecasts and run_waterfall: the same bytes as a
    notebook's calls, and the result objects a notebook can use."""
    import memforecast as mf

    catalog = _one_model_catalog(tmp_path)
    report = mf.run_report(str(tmp_path / "rep"), catalog=catalog, years=[2], universes=20, seed=3, points=(4, 3),
                           noise_study=False)
    assert report.noise_study is None and report.systematics is None and set(report.timings) == {
        "forecasts", "maps", "tables"}
    assert {str(tmp_path / "rep" / name) for name in named_files(report.index_path)} <= set(report.files)
    forecast = mf.run_forecasts(catalog=catalog, years=[2], universes=20, seed=3)
    forecast.write(str(tmp_path / "fc"))
    for name in ("forecast.csv", "p_max_snr_mem.csv", "forecast.json"):
        assert (tmp_path / "rep" / "forecast" / name).read_bytes() == (tmp_path / "fc" / name).read_bytes(), name
    assert report.table.equals(forecast.table)
    for y_axis, plane in zip(maps.Y_AXES, report.waterfalls):
        table = mf.run_waterfall(y_axis, points=(4, 3)).table
        assert plane.map.y_axis == y_axis and plane.table.equals(table)
        written = (tmp_path / "rep" / "waterfalls" / f"waterfall_mass_{y_axis}.csv").read_text()
        assert written == table.to_csv(index=False, float_format="%.6g", lineterminator="\n")
    assert "## Population forecasts" in report.text() and report.to_dict()["index"] == report.index_path


def test_a_bad_systematics_model_is_refused_before_any_work(tmp_path):
    """The figure's model is checked before anything runs or is written, naming the parameter, the value and
    the models there are."""
    import memforecast as mf

    catalog = _one_model_catalog(tmp_path)
    out = tmp_path / "rep"
    with pytest.raises(mf.InputError, match=r"systematics_model='nope' .* give one of heavy-delays-sn"):
        mf.run_report(str(out), catalog=catalog, years=[2], universes=5, noise_study=False,
                      systematics=["default"], systematics_model="nope")
    assert not out.exists()


def test_write_systematics_checks_its_figure_model_before_writing(tmp_path, grid):
    from memforecast.population.catalogs import load_models
    from memforecast.errors import InputError
    from memforecast.report.systematics_outputs import systematics_frame, write_systematics
    from memforecast.population.systematics import run_systematics

    models = load_models(_one_model_catalog(tmp_path))
    srun = run_systematics(models, [grid, grid], ["a", "b"], [{}, {}], [1], 5)
    out = tmp_path / "sys"
    with pytest.raises(InputError, match=r"figure_model='nope' is not among the forecast's models; give one of "
                                         r"heavy-delays-sn$"):
        write_systematics(srun, str(out), {}, figure_model="nope")
    assert not out.exists()
    paths, _, model = write_systematics(srun, str(out), {}, figure_model="heavy-delays-sn")
    assert model == "heavy-delays-sn" and len(paths) == 7
    frame = systematics_frame(srun)  # the same grid twice: every ratio is one where the first grid counts any
    ratios = frame[[c for c in frame.columns if c.endswith("/[a]")]].to_numpy(dtype=float)
    assert np.all((ratios == 1) | np.isnan(ratios))
