"""``memforecast report``: every table and figure of a science report, with an index.

The bundle, for one grid and one set of population models:

* ``forecast/``: the forecasts of all models for each duration (default 4 and 10 years;
  :mod:`memforecast.report.outputs`);
* ``waterfalls/``: SNR_mem and SNR_tot over (M, q) and (M, z) at the paper's reference point;
* ``detectability/``: P(log10 B > 2) over the same planes for the Gaussian and the paper's
  dispersion models;
* ``tables/``: the SNR_mem thresholds (paper Table III) for both dispersion models and the
  amplitude-precision table (Table IV);
* ``bf-noise/`` (when pyseobnr is installed): the noise study of the Bayes-factor
  approximation at the reference binary;
* ``index.md``: every figure and table with one line on how it was made.
"""

from __future__ import annotations

import json
import math
import os
import time
from fractions import Fraction

from .. import __version__, maps, stats
from ..dispersion import dispersion_model
from ..forecast import run_forecasts
from ..grid.interp import default_grid_path
from ..params import REFERENCE_BINARY
from .. import parallel
from . import figures, tables
from .outputs import write_forecast

DETECTABILITY_MODELS = ("gaussian", "paper")
#: Files of the forecast directory linked from the index.
FORECAST_TABLES = ("forecast.csv", "forecast.parquet", "forecast.tex", "p_max_snr_mem.csv", "universes.parquet",
                   "forecast.json")
TABLE_EXTENSIONS = ("md", "tex", "csv")


def command_line(subcommand, **options):
    """A ``memforecast`` command line in Markdown code, built from option values.

    Option names are the keyword names with ``_`` turned into ``-``; ``None`` and ``False``
    leave the option out, ``True`` writes the bare flag, a list or tuple writes its items
    separated by spaces: ``command_line("waterfall", y="q", points=(61, 36))`` is the code span
    of ``memforecast waterfall --y q --points 61 36``.
    """
    words = ["memforecast", subcommand]
    for name, value in options.items():
        if value is None or value is False:
            continue
        words.append("--" + name.replace("_", "-"))
        if value is not True:
            words.extend(map(str, value) if isinstance(value, (list, tuple)) else [str(value)])
    return "`" + " ".join(words) + "`"


def _number(x):
    """A number as the paper writes it: 1e4, 1e6, 1.5, 0.29."""
    text = f"{x:.0e}" if abs(x) >= 1e4 and float(f"{x:.0e}") == x else f"{x:g}"
    return text.replace("e+0", "e").replace("e+", "e")


def _angle(x):
    """An angle [rad] as a fraction of pi when it is one (``pi/3``), else as a plain number."""
    f = Fraction(x / math.pi).limit_denominator(12)
    if f and math.isclose(float(f) * math.pi, x, rel_tol=1e-12):
        return ("" if f.numerator == 1 else f"{f.numerator} ") + "pi" + ("" if f.denominator == 1 else f"/{f.denominator}")
    return _number(x)


def reference_description(ref=REFERENCE_BINARY):
    """The reference binary in one line (``M = 1e6 Msun, q = 1.5, ...``)."""
    return (f"M = {_number(ref['mass_msun'])} Msun, q = {_number(ref['q'])}, chi = {_number(ref['chi1z'])}, "
            f"{_number(ref['chi2z'])}, iota = {_angle(ref['inclination'])}, d_L = {_number(ref['distance_mpc'])} Mpc, "
            f"phi = {_angle(ref['phase'])}, psi = {_angle(ref['psi'])}, ra = {_number(ref['ra'])}, "
            f"dec = {_number(ref['dec'])}")


class _Index:
    """The files of the bundle and how ``index.md`` shows them."""

    def __init__(self, out_dir, grid):
        self.out_dir = out_dir
        self.files = []
        self.short_checksum = grid.checksum[:12]
        # --grid only for a grid other than the shipped one, so the printed commands redo the report's work
        shipped = grid.path is None or os.path.realpath(grid.path) == os.path.realpath(default_grid_path())
        self.grid_option = None if shipped else grid.path

    def rel(self, path):
        return os.path.relpath(path, self.out_dir).replace(os.sep, "/")

    def add(self, *paths):
        self.files.extend(paths)

    def directory(self, name):
        path = os.path.join(self.out_dir, name)
        os.makedirs(path, exist_ok=True)
        return path

    def figure(self, path_stem, caption, how):
        """A figure's PNG shown with its caption, how it was made and a link to its PDF."""
        self.add(path_stem + ".png", path_stem + ".pdf")
        png, pdf = self.rel(path_stem + ".png"), self.rel(path_stem + ".pdf")
        return f"![{caption}]({png})\n\n*{caption}.* {how} ([PDF]({pdf}))\n"

    @staticmethod
    def links(directory, names, labels=None):
        """Markdown links to files of a bundle directory, labelled by their names (or ``labels``)."""
        return ", ".join(f"[{label}]({directory}/{name})" for name, label in zip(names, labels or names))

    def unique_files(self):
        return [f for i, f in enumerate(self.files) if f not in self.files[:i]]


def build_report(out_dir, grid, models, years=(4, 10), n_universes=1000, seed=0, bf_noise="mean",
                 map_points=(61, 36), noise_study=True, realizations=5000, catalog=None, progress=None,
                 systematics=None, forecast_options=None, command_options=None):
    """Write the report bundle into ``out_dir``.

    Parameters
    ----------
    out_dir : str
    grid : memforecast.grid.SNRGrid
    models : list of memforecast.catalogs.PopulationModel
    years, n_universes, seed, bf_noise
        Forecast settings (:func:`memforecast.forecast.run_forecasts`).
    map_points : (int, int)
        Points along mass and the other axis of each map.
    noise_study : bool
        Run the Bayes-factor noise study (needs pyseobnr; skipped with a note when absent).
    realizations : int
        Noise realisations per distance of the noise study.
    catalog : str, optional
        Where the models came from (for the index).
    progress : callable, optional
        ``progress(stage_name)`` as each stage starts.
    forecast_options : dict, optional
        The options recorded in ``forecast/forecast.json`` (as ``memforecast forecast`` records
        them); default: the forecast settings above.
    command_options : dict, optional
        More options of the forecast command printed in the index (``model``, ``columns``,
        ``strict``), so that it redoes the report's forecasts.
    systematics : dict, optional
        Add the systematics section (:func:`memforecast.report.systematics.report_section`:
        ``grids``, ``labels``, ``provenance``, ``model``).

    Returns
    -------
    index_path : str
    files : list of str
        Every file the index names.
    timings : dict
        Seconds per stage.
    """
    os.makedirs(out_dir, exist_ok=True)
    step = progress or (lambda name: None)
    index = _Index(out_dir, grid)
    stages = {"forecasts": lambda: forecast_section(index, grid, models, years, n_universes, seed, bf_noise, catalog,
                                                    forecast_options, command_options),
              "maps": lambda: map_sections(index, grid, map_points),
              "tables": lambda: tables_section(index)}
    if noise_study:
        stages["bf-noise"] = lambda: noise_study_section(index, realizations, seed)
    if systematics is not None:
        from .systematics import report_section

        stages["systematics"] = lambda: report_section(systematics, out_dir, models, years, n_universes, seed,
                                                       bf_noise, index.files, index.figure)
    # the noise study (single-threaded waveform code) runs in a second process beside the others
    background = {name: _start_section(index, stages[name]) for name in BACKGROUND_STAGES
                  if name in stages and parallel.forking()}
    for name in background:
        step(f"{name} (in a second process)")
    timings, sections = {}, []
    for name, make_section in stages.items():
        if name in background:
            text, files, timings[name] = background[name].result()
            index.add(*files)
            sections.append(text)
            continue
        step(name)
        start = time.perf_counter()
        sections.append(make_section())
        timings[name] = time.perf_counter() - start
    index_path = os.path.join(out_dir, "index.md")
    with open(index_path, "w") as handle:
        handle.write(header(grid, models, seed, catalog) + "\n" + "\n\n".join(sections) + "\n")
    return index_path, index.unique_files(), timings


#: Stages run in a forked process while the others run here (Linux; elsewhere in turn).
BACKGROUND_STAGES = ("bf-noise",)


def _start_section(index, make_section):
    """Start ``make_section`` in a forked process; its result is (markdown, files it added, seconds).

    The index's file list is the child's copy, so the files come back with the text and the
    caller adds them when the section's turn comes: the index is the same as a serial run's.
    """
    def job():
        start = time.perf_counter()
        before = len(index.files)
        text = make_section()
        return text, index.files[before:], time.perf_counter() - start

    return parallel.start((job,))


def header(grid, models, seed, catalog=None):
    """The index's title block: package version, grid and its checksum, models and seed."""
    labels = ", ".join(m.label for m in models)
    lines = ["# memforecast report", "",
             f"memforecast {__version__}; grid `{grid.path}` (data checksum `{grid.checksum}`): {grid.describe()}.", "",
             f"Models: {labels}" + (f" from `{catalog}`" if catalog else "") + f"; seed {seed}.", ""]
    return "\n".join(lines)


def preset_calibration_sentence(models):
    """What the synthetic presets forecast were fitted to: the sentence their files record (the calibration
    record that made them, ``memforecast.catalogs.synthetic.CALIBRATION``), or the installed record's."""
    from ..catalogs.synthetic import calibration_sentence

    recorded = {((m.years[0].meta or {}).get("calibration") or {}).get("sentence") for m in models if m.years}
    recorded.discard(None)
    return recorded.pop() if len(recorded) == 1 else calibration_sentence()


def forecast_section(index, grid, models, years, n_universes, seed, bf_noise, catalog=None, options=None,
                     command_options=None):
    """Run and write the forecasts of every model and duration; their table, files and figures."""
    run = run_forecasts(models, grid, years, n_universes, seed, bf_noise)
    forecast_dir = os.path.join(index.out_dir, "forecast")
    options = options or {"catalog": catalog, "models": [m.name for m in models], "years": list(years),
                          "universes": n_universes, "seed": seed, "bf_noise": bf_noise}
    paths, _ = write_forecast(run, forecast_dir, options)
    index.add(*paths)
    synthetic = all(m.synthetic for m in models)
    models_short = f"the {len(models)} synthetic presets" if synthetic else ", ".join(m.label for m in models)
    how = (command_line("forecast", years=list(years), universes=n_universes, seed=seed, bf_noise=bf_noise,
                        catalog=catalog, grid=index.grid_option, **(command_options or {}))
           + f"; models: {models_short}; grid checksum `{index.short_checksum}`.")
    block = ["## Population forecasts", "",
             (f"**{preset_calibration_sentence(models)}**\n" if synthetic else ""),
             tables.markdown_population_table(tables.summary_frame(run.results)), f"Made with {how}", "",
             "Tables: " + index.links("forecast", FORECAST_TABLES), ""]
    memory = stats.STATISTICS.memory
    counted = memory[0].title + "".join(f" and > {c.threshold:g}" for c in memory[1:])
    for y in years:
        block.append(index.figure(os.path.join(forecast_dir, f"mem_counts_{y}yr"),
                                  f"Events per universe with {counted}, {y}-year mission", how))
    block.append(index.figure(os.path.join(forecast_dir, "p_max_snr_mem"),
                              "P(a universe has an event with SNR_mem > x)", how))
    return "\n".join(block)


def map_sections(index, grid, map_points):
    """The waterfalls (SNR_mem, SNR_tot) and detectability maps over both planes, as two sections."""
    ref_tot, ref_mem = (float(v) for v in grid.snr(**REFERENCE_BINARY))
    ref_line = (f"At the paper's reference point ({reference_description()}) the grid gives SNR_tot = {ref_tot:.1f}, "
                f"SNR_mem = {ref_mem:.2f}.")
    wdir, ddir = index.directory("waterfalls"), index.directory("detectability")
    wblock = ["## Waterfalls", "", ref_line, ""]
    spreads = ", ".join(f"`{name}` {dispersion_model(name).formula}" for name in DETECTABILITY_MODELS)
    dblock = ["## Detectability maps", "", f"P(log10 B > 2) with log10 B ~ Normal(SNR_mem^2 / (2 ln 10), sd): {spreads}.",
              ""]
    n_x, n_y = map_points
    jobs = []  # the figures, drawn together at the end (several processes at once)
    for y_axis in maps.Y_AXES:
        wmap = maps.waterfall(y_axis, grid=grid, n_mass=n_x, n_y=n_y, bf_noise="gaussian")
        plane = (f"detector-frame mass and q, d_L = {_number(wmap.fixed['distance_mpc'])} Mpc" if y_axis == "q"
                 else f"source-frame mass and redshift, q = {_number(wmap.fixed['q'])}")
        csv = os.path.join(wdir, f"waterfall_mass_{y_axis}.csv")
        with open(csv, "w") as handle:
            handle.write(wmap.to_frame().to_csv(index=False, float_format="%.6g", lineterminator="\n"))
        index.add(csv)

        def how(quantity, bf_noise=None):
            return (command_line("waterfall", y=y_axis, quantity=quantity, points=(n_x, n_y), bf_noise=bf_noise,
                                 grid=index.grid_option)
                    + f"; grid checksum `{index.short_checksum}`; other parameters at the reference point; "
                    f"table: [CSV]({index.rel(csv)}).")

        for quantity in ("snr_mem", "snr_tot"):
            stem = os.path.join(wdir, f"waterfall_{quantity}_mass_{y_axis}")
            jobs.append((figures.plot_waterfall, wmap, quantity, stem))
            wblock.append(index.figure(stem, f"{quantity} over {plane}", how(quantity)))
        for model in DETECTABILITY_MODELS:
            stem = os.path.join(ddir, f"waterfall_p_detect_mass_{y_axis}_{model}")
            jobs.append((figures.plot_waterfall, wmap.with_bf_noise(model), "p_detect", stem))
            dblock.append(index.figure(stem, f"P(log10 B > 2), {model} spread, over {plane}", how("p_detect", model)))
    figures.draw_figures(jobs)
    return "\n".join(wblock) + "\n\n" + "\n".join(dblock)


def tables_section(index):
    """The SNR_mem thresholds of each detectability model (Table III) and the amplitude-precision table (IV)."""
    tdir = os.path.join(index.out_dir, "tables")
    block = ["## Threshold and precision tables", ""]
    for model in DETECTABILITY_MODELS:
        index.add(*tables.write_threshold_tables(model, tdir))
        frame = tables.threshold_frame(model)
        block += [f"**SNR_mem thresholds, `{model}` spread** ({command_line('thresholds', bf_noise=model)}; no "
                  "detection below: P(log10 B > 2) < 16 % / 2.3 %; always detected above: P(fail) below those; the "
                  "paper's Table III beside)", "", tables.markdown_table(frame, tables.THRESHOLD_FORMATS),
                  "Files: " + index.links("tables", [f"thresholds_{model}.{ext}" for ext in TABLE_EXTENSIONS],
                                          TABLE_EXTENSIONS), ""]
    precision = tables.precision_frame()
    block += ["**SNR_mem needed for an amplitude precision** (delta_gamma = 2.5 SNR_mem^-1.1; the paper's Table IV "
              "beside)", "", tables.markdown_table(precision, tables.PRECISION_FORMATS), tables.rounding_note(precision),
              "", "Files: " + index.links("tables", [f"amplitude_precision.{ext}" for ext in TABLE_EXTENSIONS],
                                          TABLE_EXTENSIONS), ""]
    return "\n".join(block)


def noise_study_section(index, realizations, seed):
    """Run the Bayes-factor noise study at the reference binary, or say why not."""
    try:
        from ..bfnoise import run_noise_study
        from ..snr import DEFAULT_MODEL, binary_signal, channel_signals

        binary, signal, _ = binary_signal(**REFERENCE_BINARY)
        channels = channel_signals(signal, binary)
    except ImportError as error:
        return ("## Bayes-factor noise study\n\nSkipped: the waveform packages are not installed "
                f"({error}); run `memforecast bf-noise` where they are.\n")
    study = run_noise_study(channels, binary.distance_mpc, realizations, seed)
    stem = os.path.join(index.directory("bf-noise"), "bf_noise")
    figures.plot_noise_study(study, stem, f"{DEFAULT_MODEL} at the reference point; {realizations} realisations, "
                                          f"seed {seed}")
    with open(stem + ".json", "w") as handle:
        json.dump(study.to_dict(), handle, indent=1, sort_keys=True)
    index.add(stem + ".json")
    d = study.to_dict()
    how = (command_line("bf-noise", realizations=realizations, seed=seed)
           + f" (reference binary, {DEFAULT_MODEL}, direct spectra); [JSON]({index.rel(stem + '.json')}).")
    lines = ["## Bayes-factor noise study", "",
             f"Fitted mean slope {d['mean_slope']:.4f} ± {d['mean_slope_err']:.4f} (Gaussian noise 0.2171), spread "
             f"coefficient {d['sd_coefficient']:.4f} ± {d['sd_coefficient_err']:.4f} (1/ln 10 = 0.4343); memory-free "
             f"data at SNR_mem = {d['null_snr_mem']:.2f}: mean {d['null_mean']:.3f} (expected {d['null_mean_expected']:.3f}), "
             f"false detections {d['false_detection_rate']:.2e} ± {d['false_detection_rate_err']:.1e} (closed form "
             f"{d['false_detection_prediction']:.2e}).", "",
             index.figure(stem, "Delta log10 L over noise realisations against SNR_mem, and on memory-free data", how)]
    return "\n".join(lines)


def named_files(index_path):
    """Relative paths of every file ``index.md`` links or shows."""
    import re

    with open(index_path) as handle:
        text = handle.read()
    return sorted(set(re.findall(r"\]\(([^)]+)\)", text)))

