"""The files of a systematics table (the same universes on several grids): its tables, figure and record.

:mod:`memforecast.population.systematics` runs the forecasts; this module turns a
:class:`~memforecast.population.systematics.SystematicsRun` into the table (:func:`systematics_frame`) and writes
it (:func:`write_systematics`):

==========================================  =============================================
file                                        content
==========================================  =============================================
systematics.csv / .md / .tex / .txt         one row per (model, duration): each grid's
                                            counts side by side, ratios to the first grid
                                            (.txt: then the events each grid could not place)
systematics.json                            every grid's provenance (name, configuration,
                                            checksum, how built), options, caption, the
                                            events each grid could not place (outside_grid)
systematics_p_max_{model}.png / .pdf        P(max SNR_mem > x) per grid for one model
==========================================  =============================================
"""

from __future__ import annotations

import json
import math
import os

from .. import __version__
from ..population import stats
from ..runtime.provenance import platform_fingerprint
from ..errors import InputError
from ..population.systematics import P_MAX_LEVEL, caption, outside_grid, outside_grid_text, quantities
from . import figures, tables
from .outputs import OutputFiles


def _ratio(value, reference):
    if reference == 0 or not math.isfinite(reference) or not math.isfinite(value):
        return float("nan")
    return value / reference


def systematics_frame(srun):
    """One row per (model, duration): each quantity per grid, then its ratio to the first grid.

    Rows in the order of the forecast tables (:func:`memforecast.report.tables.ordered`). Columns:
    ``model``, ``label``, ``years``, ``universes``, then for each quantity of
    :func:`memforecast.population.systematics.quantities` and each grid ``<stem>[<grid>]``, and for each later
    grid ``<stem>[<grid>]/[<first>]``.
    """
    import pandas as pd

    first = srun.labels[0]
    keyed = [{(r.model.name, r.years): r for r in run.results} for run in srun.runs]
    rows = []
    for r in tables.ordered(srun.first.results):
        key = (r.model.name, r.years)
        row = {"model": r.model.name, "label": r.model.label, "years": r.years, "universes": r.n_universes}
        for q in quantities():
            stem, summary_key = q.stem, q.summary_key
            for label, results in zip(srun.labels, keyed):
                row[f"{stem}[{label}]"] = float(results[key].summary[summary_key])
            for label, results in zip(srun.labels[1:], keyed[1:]):
                row[f"{stem}[{label}]/[{first}]"] = _ratio(float(results[key].summary[summary_key]),
                                                          float(r.summary[summary_key]))
        rows.append(row)
    return pd.DataFrame(rows)


def _fmt(value, quantity):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "N/A"
    if quantity.is_probability:
        return f"{value:.3f}"
    return f"{value:g}"


def display_frame(srun, years):
    """The table for one duration as strings: per quantity one column per grid; later grids' cells
    carry their ratio to the first grid in parentheses."""
    import pandas as pd

    frame = systematics_frame(srun)
    frame = frame[frame["years"] == years]
    first = srun.labels[0]
    out = {"model": list(frame["label"])}
    for q in quantities():
        stem, heading = q.stem, q.heading
        out[f"{heading} [{first}]"] = [_fmt(v, q) for v in frame[f"{stem}[{first}]"]]
        for label in srun.labels[1:]:
            values = frame[f"{stem}[{label}]"]
            ratios = frame[f"{stem}[{label}]/[{first}]"]
            out[f"{heading} [{label}]"] = [
                _fmt(v, q) + (f" ({r:.2f})" if math.isfinite(r) else "") for v, r in zip(values, ratios)]
    return pd.DataFrame(out)


def text_table(srun):
    """The table(s) for the terminal, one block per duration, with the caption."""
    blocks = []
    for years in sorted({r.years for r in srun.first.results}):
        frame = display_frame(srun, years)
        widths = {c: max(len(c), *(len(v) for v in frame[c])) for c in frame.columns}
        lines = ["  ".join(c.ljust(widths[c]) for c in frame.columns)]
        lines += ["  ".join(str(row[c]).ljust(widths[c]) for c in frame.columns) for _, row in frame.iterrows()]
        blocks.append(caption(srun, years) + "\n" + "\n".join(lines))
    return "\n\n".join(blocks + [outside_grid_text(srun)])


def markdown(srun):
    """The systematics table as Markdown: one captioned table per mission duration."""
    parts = []
    for years in sorted({r.years for r in srun.first.results}):
        parts.append(f"*{caption(srun, years)}*\n\n" + tables.markdown_table(display_frame(srun, years)))
    return "\n".join(parts)


def _latex_escape(text):
    return (text.replace("\\", r"\textbackslash{}").replace("_", r"\_").replace("%", r"\%").replace("&", r"\&")
            .replace(">", r"$>$").replace("#", r"\#"))


def latex(srun):
    """One LaTeX table per duration: per quantity a column group of the grids, then the ratios."""
    out = []
    for years in sorted({r.years for r in srun.first.results}):
        frame = display_frame(srun, years)
        n_cols = len(frame.columns)
        out.append(r"\begin{table*}" + "\n" + r"\centering" + "\n" + r"\scriptsize" + "\n"
                   + r"\begin{tabular}{l" + "r" * (n_cols - 1) + "}\n" + r"\hline" + "\n")
        out.append(" & ".join(_latex_escape(c) for c in frame.columns) + r" \\ \hline" + "\n")
        for _, row in frame.iterrows():
            out.append(" & ".join(_latex_escape(str(row[c])) for c in frame.columns) + r" \\" + "\n")
        out.append(r"\hline" + "\n" + r"\end{tabular}" + "\n"
                   + r"\caption{" + _latex_escape(caption(srun, years)) + "}\n" + r"\end{table*}" + "\n\n")
    return "".join(out)


def plot_p_max_per_grid(srun, model_name, path_stem):
    """P(max SNR_mem > x) against x for one model, one curve per grid, one panel per duration."""
    durations = sorted({r.years for r in srun.first.results})
    fig, axes = figures.new_figure(1, len(durations), figsize=(5.2 * len(durations), 4.0), squeeze=False,
                                   sharey=True)
    model_label = model_name
    for ax, years in zip(axes.flat, durations):
        for label, run in zip(srun.labels, srun.runs):
            r = next(r for r in run.results if r.model.name == model_name and r.years == years)
            model_label = r.model.label
            figures.p_max_curve(ax, r, f"grid {label}")
        figures.style_p_max_axis(ax, f"{model_label}, {years}-year mission (shared universes)", fontsize=9)
        ax.legend(fontsize=8)
    axes.flat[0].set_ylabel(r"$P(\max \rho_\mathrm{mem} > x)$ over universes")
    fig.tight_layout()
    return figures.save(fig, path_stem)


def default_figure_model(srun):
    """The model whose P(max SNR_mem > x) differs most between grids at the table's level x
    (:data:`memforecast.population.systematics.P_MAX_LEVEL`; the first model if none differ)."""
    p_max_key = stats.STATISTICS.p_max_keys(P_MAX_LEVEL)[0]
    best, spread = srun.first.results[0].model.name, -1.0
    for r in srun.first.results:
        values = [next(o for o in run.results if o.model.name == r.model.name and o.years == r.years)
                  .summary[p_max_key] for run in srun.runs]
        if max(values) - min(values) > spread:
            best, spread = r.model.name, max(values) - min(values)
    return best


def check_figure_model(model_names, figure_model, parameter="figure_model"):
    """Refuse a figure model that is not among ``model_names``, naming ``parameter``, the value and the choices.

    Raises
    ------
    InputError
        If ``figure_model`` (not None) is not in ``model_names``.
    """
    names = list(dict.fromkeys(model_names))
    if figure_model is not None and figure_model not in names:
        raise InputError(f"{parameter}={figure_model!r} is not among the forecast's models; give one of "
                         f"{', '.join(names)}")


def write_systematics(srun, out_dir, options, figure_model=None):
    """Write the systematics tables, the figure and the JSON record into ``out_dir``.

    Parameters
    ----------
    srun : memforecast.population.systematics.SystematicsRun
    out_dir : str
    options : dict
        What ``systematics.json`` records under ``options``.
    figure_model : str, optional
        The model of the figure (default: :func:`default_figure_model`); checked before anything is written.

    Returns
    -------
    paths : list of str
    text : str
        The table for the terminal.
    figure_model : str
        The model shown in the figure.

    Raises
    ------
    InputError
        If ``figure_model`` is not one of the run's models (nothing is written).
    """
    check_figure_model([r.model.name for r in srun.first.results], figure_model)
    model = figure_model or default_figure_model(srun)
    files = OutputFiles(out_dir)
    paths = files.paths
    frame = systematics_frame(srun)
    files.write_bytes("systematics.csv", tables.to_csv_bytes(frame))
    files.write_text("systematics.md", markdown(srun))
    files.write_text("systematics.tex", latex(srun))
    text = text_table(srun)
    files.write_text("systematics.txt", text + "\n")
    paths.extend(plot_p_max_per_grid(srun, model, os.path.join(out_dir, f"systematics_p_max_{model}")))
    record = {"memforecast_version": __version__, "platform": platform_fingerprint(), "options": options,
              "grids": srun.provenance,
              "captions": {str(y): caption(srun, y) for y in sorted({r.years for r in srun.first.results})},
              "figure_model": model, "outside_grid": outside_grid(srun), "data_checksum": tables.data_checksum([frame])}
    files.write_text("systematics.json", json.dumps(record, indent=1, sort_keys=True, default=str) + "\n")
    return paths, text, model
