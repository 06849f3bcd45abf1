"""The tutorials show what the command line gives: the documentation build executes the notebooks
(docs/conf.py, myst-nb's cache mode; the ``site`` fixture of tests/conftest.py), and the executed first
notebook's outputs hold the values of `snr --grid` and `forecast --years 4` (docs/tutorials/).

The notebooks are executed once, by the build; this file reads what they showed."""

import glob
import json
import os

import nbformat
import pandas as pd
import pytest

from memforecast.cli import main

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))
TUTORIALS = os.path.join(ROOT, "docs", "tutorials")
SHIPPED = os.path.join(ROOT, "grids", "default.parquet")
pytestmark = pytest.mark.skipif(not os.path.isfile(SHIPPED), reason="no shipped grid in this checkout")


def _executed(site, name):
    """The notebook as the build executed it."""
    return nbformat.read(site.parent / "jupyter_execute" / "tutorials" / f"{name}.ipynb", as_version=4)


def _shown(cell):
    """The text a code cell showed: its printed lines and its result's plain text."""
    return "".join(o.get("text", "") + o.get("data", {}).get("text/plain", "") for o in cell.outputs)


def _parse_frame(text):
    """The columns of a DataFrame's plain-text repr (whitespace-free cells; wrapped column blocks joined)."""
    columns = {}
    for block in text.strip("\n").split("\n\n"):
        header, *rows = [line.rstrip(" \\").split() for line in block.splitlines()]
        for j, name in enumerate(header):
            columns[name] = [row[j + 1] for row in rows]
    return columns


def _cell(notebook, needle):
    (cell,) = [c for c in notebook.cells if c.cell_type == "code" and needle in c.source]
    return cell


def test_the_notebooks_are_stored_without_outputs():
    notebooks = sorted(glob.glob(os.path.join(TUTORIALS, "*.ipynb")))
    assert {os.path.basename(p) for p in notebooks} >= {"population_forecast.ipynb", "own_catalogue.ipynb",
                                                        "grids.ipynb"}
    for path in notebooks:
        notebook = nbformat.read(path, as_version=4)
        stored = [i for i, c in enumerate(notebook.cells)
                  if c.cell_type == "code" and (c.outputs or c.execution_count is not None)]
        assert not stored, f"{path}: cells {stored} hold outputs (the build produces them)"


def test_every_notebook_ran_and_the_first_shows_its_figures(site):
    for path in glob.glob(os.path.join(TUTORIALS, "*.ipynb")):
        notebook = _executed(site, os.path.basename(path)[:-6])
        code = [c for c in notebook.cells if c.cell_type == "code"]
        assert code and all(c.execution_count is not None for c in code), path
        assert not [o for c in code for o in c.outputs if o.output_type == "error"], path
    forecast = _executed(site, "population_forecast")
    figures = [o for c in forecast.cells if c.cell_type == "code" for o in c.outputs if "image/png" in o.get("data", {})]
    assert len(figures) >= 2  # the forecast's P(max) curves and the waterfall


def test_the_tutorial_shows_the_values_of_the_commands(site, tmp_path, capsys):
    notebook = _executed(site, "population_forecast")
    assert main(["snr", "--mass", "1e6", "--q", "1.5", "--chi1", "0.4", "--chi2", "0.4", "--distance", "1e4",
                 "--inclination", "1.047", "--phase", "1", "--psi", "0", "--ra", "0.74", "--dec", "0.29",
                 "--grid", "default", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    shown = _shown(_cell(notebook, "snr_from_grid"))
    assert f"snr_tot={cli['snr_tot']!r}, snr_mem={cli['snr_mem']!r}" in shown, shown

    assert main(["forecast", "--years", "4", "--universes", "1000", "--seed", "0", "--no-progress",
                 "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    table = pd.read_csv(tmp_path / "forecast.csv")
    cell = _cell(notebook, "run_forecasts")
    columns = ["model", "years", "n_detected_median", "n_snr_mem_gt_3_median", "n_snr_mem_gt_5_median",
               "p_max_snr_mem_gt_20"]
    assert all(f"\"{c}\"" in cell.source for c in columns)  # the columns the notebook shows
    shown = _parse_frame(_shown(cell))
    assert list(shown) == columns and shown["model"] == list(table["model"]), shown
    for column in columns[1:]:
        assert [float(v) for v in shown[column]] == list(table[column]), column
