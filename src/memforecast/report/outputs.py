"""Everything ``memforecast forecast`` writes into its output directory.

=====================================  ==================================================
file                                   content
=====================================  ==================================================
forecast.csv / .parquet / .tex         one row per (model, duration): counts, P(max), BF
p_max_snr_mem.csv                      P(max SNR_mem > x) per model, duration and x
universes.parquet                      the per-universe values behind every statistic
forecast.json                          inputs (catalogue files and their SHA-256, grid and
                                       its checksum), seed, options, package version, the
                                       CPU instruction set and library versions (provenance),
                                       drops, each model's random-stream key (its name is
                                       an input), the SHA-256 of every other file here
                                       (figures included) and the data checksum
mem_counts_{T}yr.png / .pdf            histograms of N(SNR_mem > 3), N(SNR_mem > 5)
p_max_snr_mem.png / .pdf               P(max SNR_mem > x) curves, one panel per duration
=====================================  ==================================================

No file holds a timestamp or a timing, so the same inputs and seed give the same bytes.
"""

from __future__ import annotations

import json
import os

from .. import __version__
from ..runtime.provenance import file_checksum, platform_fingerprint
from ..population.universes import STREAM_RULE, stream_key
from . import figures, tables


def run_record(run, options):
    """The JSON record of a forecast run (no timestamps)."""
    models = {}
    for r in run.results:
        m = r.model
        if m.name in models:
            continue
        models[m.name] = {
            "directory": m.directory, "synthetic": m.synthetic, "preset": m.meta or None,
            "calibration": ((m.years[0].meta or {}).get("calibration") if m.years else None),
            "files": [{"name": os.path.basename(c.path), "sha256": c.checksum, "rows": c.n_read,
                       "dropped": c.dropped, "swapped": c.swapped} for c in m.years],
            "not_read": m.skipped, "events_read": m.n_read, "events_in_grid": int(r.population.mass_msun.size),
            "dropped": r.population.drop_summary(), "dropped_fraction": r.population.dropped_fraction,
        }
    grid = run.grid
    streams = {r.model.name: {} for r in run.results}
    for r in run.results:
        streams[r.model.name][str(r.years)] = list(stream_key(r.model.name, r.years))
    return {"memforecast_version": __version__, "platform": platform_fingerprint(), "options": options,
            "grid": {"path": grid.path, "data_checksum": grid.checksum, "description": grid.describe()},
            "models": models, "random_streams": {"rule": STREAM_RULE, "spawn_keys": streams}}


class OutputFiles:
    """The files one writer puts in one directory, in the order it names them.

    ``files.path(name)`` creates nothing but the directory; it returns the path of ``name`` in
    it and records it in ``files.paths``; ``write_bytes``/``write_text`` also write it.
    """

    def __init__(self, out_dir):
        os.makedirs(out_dir, exist_ok=True)
        self.out_dir = out_dir
        self.paths = []

    def path(self, name):
        path = os.path.join(self.out_dir, name)
        self.paths.append(path)
        return path

    def write_bytes(self, name, data):
        with open(self.path(name), "wb") as handle:
            handle.write(data)

    def write_text(self, name, text):
        with open(self.path(name), "w") as handle:
            handle.write(text)


def prepare_writing():
    """Set up, ahead of :func:`write_forecast`, what it needs on first use: matplotlib for the figures
    (:func:`memforecast.report.figures.prepare_drawing`) and pandas for the tables. The CLI runs it
    while the models' processes work."""
    import pandas  # noqa: F401

    figures.prepare_drawing()


def write_forecast(run, out_dir, options):
    """Write the tables, figures and JSON record of ``run`` into ``out_dir``.

    Returns
    -------
    paths : list of str
    text : str
        The paper-style table as text (for the terminal).
    """
    files = OutputFiles(out_dir)
    paths = files.paths
    years = sorted({r.years for r in run.results})
    # the figures are drawn in other processes while the tables are written here
    figure_jobs = [(figures.plot_memory_count_histograms, run.results, y, os.path.join(out_dir, f"mem_counts_{y}yr"))
                   for y in years]
    figure_jobs.append((figures.plot_p_max_snr_mem, run.results, os.path.join(out_dir, "p_max_snr_mem")))
    figure_paths = figures.start_figures(figure_jobs)
    summary = tables.summary_frame(run.results)
    p_max = tables.p_max_frame(run.results)
    per_universe = tables.universes_frame(run.results)
    summary_csv, p_max_csv = tables.to_csv_bytes(summary), tables.to_csv_bytes(p_max)
    files.write_bytes("forecast.csv", summary_csv)
    tables.write_parquet(summary, files.path("forecast.parquet"))
    files.write_text("forecast.tex", tables.latex_table(summary))
    files.write_bytes("p_max_snr_mem.csv", p_max_csv)
    tables.write_parquet(per_universe, files.path("universes.parquet"))
    record = run_record(run, options)
    record["data_checksum"] = tables.data_checksum([summary_csv, p_max_csv, per_universe])  # the files' bytes, once
    paths.extend(figure_paths())  # the figure processes are done: every output is complete
    record["outputs"] = {os.path.basename(p): file_checksum(p) for p in paths}
    files.write_text("forecast.json", json.dumps(record, indent=1, sort_keys=True, default=_json_default) + "\n")
    return paths, tables.text_table(summary)


def _json_default(value):
    import numpy as np

    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
