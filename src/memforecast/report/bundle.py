"""The files and ``index.md`` of the science-report bundle (``memforecast report``), from computed results.

:func:`memforecast.commands.run_report` runs the bundle's computations through the application
layer (:mod:`memforecast.commands`: the forecasts, waterfalls, noise study and systematics table
that the commands and notebooks run) and hands each result to a section writer here, which writes
its files and returns its part of the index.  The bundle, for one grid and one set of population
models:

* ``forecast/``: the forecasts of all models for each duration (default 4 and 10 years;
  :mod:`memforecast.report.outputs`);
* ``waterfalls/``: SNR_mem and SNR_tot over (M, q) and (M, z) at the paper's reference point;
* ``detectability/``: P(log10 B > 2) over the same planes for the Gaussian and the paper's
  dispersion models;
* ``tables/``: the SNR_mem thresholds (paper Table III) for both dispersion models and the
  amplitude-precision table (Table IV);
* ``bf-noise/`` (when pyseobnr is installed): the noise study of the Bayes-factor
  approximation at the reference binary;
* ``systematics/`` (with ``--systematics``): the same universes on several grids
  (:mod:`memforecast.report.systematics_outputs`);
* ``index.md``: every figure and table with one line on how it was made.
"""

from __future__ import annotations

import json
import math
import os
from fractions import Fraction

from .. import __version__
from ..population import stats
from ..physics.dispersion import dispersion_model
from ..grid.interp import default_grid_path
from ..physics.params import REFERENCE_BINARY
from . import figures, tables
from .systematics_outputs import markdown as systematics_markdown

DETECTABILITY_MODELS = ("gaussian", "paper")
"""The detectability models whose thresholds and maps the report shows (``memforecast.physics.dispersion``)."""
#: The bundle's directory of the forecasts.
FORECAST_DIR = "forecast"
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


class Index:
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


def header(grid, models, seed, catalog=None):
    """The index's title block: package version, grid and its checksum, models and seed."""
    labels = ", ".join(m.label for m in models)
    lines = ["# memforecast report", "",
             f"memforecast {__version__}; grid `{grid.path}` (data checksum `{grid.checksum}`): {grid.describe()}.", "",
             f"Models: {labels}" + (f" from `{catalog}`" if catalog else "") + f"; seed {seed}.", ""]
    return "\n".join(lines)


def preset_calibration_sentence(models):
    """What the synthetic presets forecast were fitted to: the sentence their files record (the calibration
    record that made them, ``memforecast.population.catalogs.synthetic.CALIBRATION``), or the installed record's."""
    from ..population.catalogs.synthetic import calibration_sentence

    recorded = {((m.years[0].meta or {}).get("calibration") or {}).get("sentence") for m in models if m.years}
    recorded.discard(None)
    return recorded.pop() if len(recorded) == 1 else calibration_sentence()


def forecast_section(index, table, models, years, universes, seed, bf_noise, catalog=None,
                     command_options=None):
    """The forecasts' part of the index: their table (``table``, :func:`memforecast.report.tables.summary_frame`),
    files and figures (written by :meth:`memforecast.commands.Forecast.write` into ``forecast/``, their paths
    already added to ``index``), and the ``memforecast forecast`` command that redoes them."""
    forecast_dir = os.path.join(index.out_dir, FORECAST_DIR)
    synthetic = all(m.synthetic for m in models)
    models_short = f"the {len(models)} synthetic presets" if synthetic else ", ".join(m.label for m in models)
    how = (command_line("forecast", years=list(years), universes=universes, seed=seed, bf_noise=bf_noise,
                        catalog=catalog, grid=index.grid_option, **(command_options or {}))
           + f"; models: {models_short}; grid checksum `{index.short_checksum}`.")
    block = ["## Population forecasts", "",
             (f"**{preset_calibration_sentence(models)}**\n" if synthetic else ""),
             tables.markdown_population_table(table), f"Made with {how}", "",
             "Tables: " + index.links("forecast", FORECAST_TABLES), ""]
    memory = stats.STATISTICS.memory
    counted = memory[0].title + "".join(f" and > {c.threshold:g}" for c in memory[1:])
    for y in years:
        block.append(index.figure(os.path.join(forecast_dir, f"mem_counts_{y}yr"),
                                  f"Events per universe with {counted}, {y}-year mission", how))
    block.append(index.figure(os.path.join(forecast_dir, "p_max_snr_mem"),
                              "P(a universe has an event with SNR_mem > x)", how))
    return "\n".join(block)


def map_sections(index, grid, waterfalls, map_points):
    """Write the waterfalls (SNR_mem, SNR_tot) and detectability maps of each plane; their two sections.

    ``waterfalls`` are the :class:`memforecast.commands.Waterfall` of each plane of
    :data:`memforecast.population.maps.Y_AXES`, with the Gaussian spread; each plane's table is written once, its
    figures are drawn together at the end (several processes at once).
    """
    ref_tot, ref_mem = (float(v) for v in grid.snr(**REFERENCE_BINARY))
    ref_line = (f"At the paper's reference point ({reference_description()}) the grid gives SNR_tot = {ref_tot:.1f}, "
                f"SNR_mem = {ref_mem:.2f}.")
    wdir, ddir = index.directory("waterfalls"), index.directory("detectability")
    wblock = ["## Waterfalls", "", ref_line, ""]
    spreads = ", ".join(f"`{name}` {dispersion_model(name).formula}" for name in DETECTABILITY_MODELS)
    dblock = ["## Detectability maps", "", f"P(log10 B > 2) with log10 B ~ Normal(SNR_mem^2 / (2 ln 10), sd): {spreads}.",
              ""]
    n_x, n_y = map_points
    jobs = []
    for wf in waterfalls:
        wmap, y_axis = wf.map, wf.map.y_axis
        plane = (f"detector-frame mass and q, d_L = {_number(wmap.fixed['distance_mpc'])} Mpc" if y_axis == "q"
                 else f"source-frame mass and redshift, q = {_number(wmap.fixed['q'])}")
        csv = wf.write_table(os.path.join(wdir, f"waterfall_mass_{y_axis}.csv"))
        index.add(csv)

        def how(quantity, bf_noise=None, y_axis=y_axis, csv=csv):
            return (command_line("waterfall", y=y_axis, quantity=quantity, points=(n_x, n_y), bf_noise=bf_noise,
                                 grid=index.grid_option)
                    + f"; grid checksum `{index.short_checksum}`; other parameters at the reference point; "
                    f"table: [CSV]({index.rel(csv)}).")

        for quantity in ("snr_mem", "snr_tot"):
            stem = os.path.join(wdir, wf.file_stem(quantity))
            jobs.append((figures.plot_waterfall, wmap, quantity, stem))
            wblock.append(index.figure(stem, f"{quantity} over {plane}", how(quantity)))
        for model in DETECTABILITY_MODELS:
            spread = wf.with_bf_noise(model)
            stem = os.path.join(ddir, spread.file_stem("p_detect"))
            jobs.append((figures.plot_waterfall, spread.map, "p_detect", stem))
            dblock.append(index.figure(stem, f"P(log10 B > 2), {model} spread, over {plane}", how("p_detect", model)))
    figures.draw_figures(jobs)
    return "\n".join(wblock) + "\n\n" + "\n".join(dblock)


def tables_section(index, thresholds):
    """The SNR_mem thresholds of each detectability model (Table III) and the amplitude-precision table (IV).

    ``thresholds``: the :class:`memforecast.commands.Thresholds` of each model of :data:`DETECTABILITY_MODELS`
    (:func:`memforecast.commands.run_thresholds`), written as ``memforecast thresholds`` writes them.
    """
    tdir = os.path.join(index.out_dir, "tables")
    block = ["## Threshold and precision tables", ""]
    for result in thresholds:
        model, frame = result.bf_noise, result.table
        index.add(*result.write(tdir))
        block += [f"**SNR_mem thresholds, `{model}` spread** ({command_line('thresholds', bf_noise=model)}; no "
                  "detection below: P(log10 B > 2) < 16 % / 2.3 %; always detected above: P(fail) below those; the "
                  "paper's Table III beside)", "", tables.markdown_table(frame, tables.THRESHOLD_FORMATS),
                  "Files: " + index.links("tables", [f"thresholds_{model}.{ext}" for ext in TABLE_EXTENSIONS],
                                          TABLE_EXTENSIONS), ""]
    precision = thresholds[-1].precision
    block += ["**SNR_mem needed for an amplitude precision** (delta_gamma = 2.5 SNR_mem^-1.1; the paper's Table IV "
              "beside)", "", tables.markdown_table(precision, tables.PRECISION_FORMATS), tables.rounding_note(precision),
              "", "Files: " + index.links("tables", [f"amplitude_precision.{ext}" for ext in TABLE_EXTENSIONS],
                                          TABLE_EXTENSIONS), ""]
    return "\n".join(block)


def noise_study_skipped(error):
    """The noise study's section when its waveform package is not installed."""
    return ("## Bayes-factor noise study\n\nSkipped: the waveform packages are not installed "
            f"({error}); run `memforecast bf-noise` where they are.\n")


def noise_study_section(index, result, realizations, seed, model):
    """Write the noise study at the reference binary (figure and JSON) into ``bf-noise/``; its section.

    ``result`` is the :class:`memforecast.commands.NoiseStudyResult` of the reference binary, ``model``
    its waveform model.
    """
    stem = os.path.join(index.directory("bf-noise"), "bf_noise")
    figures.plot_noise_study(result.study, stem, f"{model} at the reference point; {realizations} realisations, "
                                                 f"seed {seed}")
    d = result.to_dict()
    with open(stem + ".json", "w") as handle:
        json.dump(d, handle, indent=1, sort_keys=True)
    index.add(stem + ".json")
    how = (command_line("bf-noise", realizations=realizations, seed=seed)
           + f" (reference binary, {model}, direct spectra); [JSON]({index.rel(stem + '.json')}).")
    lines = ["## Bayes-factor noise study", "",
             f"Fitted mean slope {d['mean_slope']:.4f} ± {d['mean_slope_err']:.4f} (Gaussian noise 0.2171), spread "
             f"coefficient {d['sd_coefficient']:.4f} ± {d['sd_coefficient_err']:.4f} (1/ln 10 = 0.4343); memory-free "
             f"data at SNR_mem = {d['null_snr_mem']:.2f}: mean {d['null_mean']:.3f} (expected {d['null_mean_expected']:.3f}), "
             f"false detections {d['false_detection_rate']:.2e} ± {d['false_detection_rate_err']:.1e} (closed form "
             f"{d['false_detection_prediction']:.2e}).", "",
             index.figure(stem, "Delta log10 L over noise realisations against SNR_mem, and on memory-free data", how)]
    return "\n".join(lines)


def systematics_section(index, srun, paths, model, years, universes, seed, bf_noise):
    """The ``## Systematics`` section of ``memforecast report --systematics NAME...``.

    ``srun`` is the :class:`memforecast.population.systematics.SystematicsRun`, ``paths`` the files its writer
    (:func:`memforecast.report.systematics_outputs.write_systematics`) wrote into ``systematics/``,
    ``model`` the figure's model.
    """
    sys_dir = os.path.join(index.out_dir, "systematics")
    index.add(*(p for p in paths if not p.endswith((".png", ".pdf"))))
    grids_cmd = " ".join(f"--grid {label}" for label in srun.labels)
    how = (f"`memforecast forecast {grids_cmd} --years {' '.join(map(str, years))} --universes {universes} "
           f"--seed {seed} --bf-noise {bf_noise}`; grids: "
           + ", ".join(f"{p['name'] or p['path']} (checksum `{p['data_checksum'][:12]}`)" for p in srun.provenance)
           + ".")
    block = ["## Systematics: the same universes on several grids", "", systematics_markdown(srun), f"Made with {how}",
             "", "Grids:", ""]
    for p in srun.provenance:
        built = p.get("built") or {}
        block.append(f"- **{p['name'] or p['path']}**: {p['description']}; `{p['path']}`, data checksum "
                     f"`{p['data_checksum']}`; built by {built.get('command', 'unknown')}"
                     + (f" in {built['build_seconds']:.0f} s" if built.get("build_seconds") else "") + ".")
    block += ["", "Tables: " + ", ".join(f"[{n}](systematics/{n})" for n in (
        "systematics.csv", "systematics.md", "systematics.tex", "systematics.json")), ""]
    label = next(r.model.label for r in srun.first.results if r.model.name == model)
    block.append(index.figure(os.path.join(sys_dir, f"systematics_p_max_{model}"),
                              f"P(max SNR_mem > x) of {label} on each grid (shared universes)", how))
    return "\n".join(block)


def named_files(index_path):
    """Relative paths of every file ``index.md`` links or shows."""
    import re

    with open(index_path) as handle:
        text = handle.read()
    return sorted(set(re.findall(r"\]\(([^)]+)\)", text)))

