"""The science-report bundle: what ``memforecast report`` runs, through the same functions as the commands.

:func:`run_report` runs each computation of the bundle once, through this layer: the forecasts
(:func:`run_forecasts`), the waterfall planes (:func:`run_waterfall`), the Bayes-factor noise study at
the reference binary (:func:`run_noise_study`) and, with ``systematics``, the systematics table
(:func:`run_systematics`); the threshold and precision tables are those of ``memforecast thresholds``
(:mod:`memforecast.report.tables`).  Each result goes to its section writer in
:mod:`memforecast.report.bundle`, which writes its files and its part of ``index.md``.

The orchestration lives here, not in ``report/``, because the import order is one way
(docs/design.md §3): ``report/`` writes tables and figures and sits below this layer, which calls it.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from ..population.stats import N_ORDERINGS
from ..population.universes import DEFAULT_UNIVERSES
from .bfnoise import run_noise_study
from .forecast import _population, run_forecasts, run_systematics
from .grids import check_grid_spec, resolve_grid
from .thresholds import run_thresholds
from .waterfall import check_points, run_waterfall
from ..physics.params import REFERENCE_BINARY, check_count, check_name
from ..population.forecast import check_run_values
from ..physics.waveforms import DEFAULT_MODEL
from ..population.maps import Y_AXES
from ..report.systematics_outputs import check_figure_model, default_figure_model
from ..runtime.executors import ProcessExecutor
from ..runtime.progress import as_progress

if TYPE_CHECKING:
    import pandas as pd

    from ..report.bundle import Index
    from .bfnoise import NoiseStudyResult
    from .forecast import Forecast, ModelsSpec, Systematics
    from .grids import GridSpec
    from .waterfall import Waterfall

#: Stages run in a forked process while the others run here (Linux; elsewhere in turn).
BACKGROUND_STAGES = ("bf-noise",)


@dataclass
class Report:
    """A report bundle written into a directory, with the results behind it.

    The bundle is written while it is computed (its noise study runs and draws in a second process
    beside the forecasts, and ``index.md`` links its files by their place in ``out_dir``), so a
    report has no ``write``: give :func:`run_report` the directory.

    Attributes
    ----------
    index_path : str
        The bundle's ``index.md``.
    files : list of str
        Every file the index names, in its order.
    timings : dict
        Seconds per stage (``forecasts``, ``maps``, ``tables``, ``bf-noise``, ``systematics``).
    forecast : Forecast
        The forecasts of ``forecast/``.
    waterfalls : list of Waterfall
        The planes of ``waterfalls/`` and ``detectability/``, one per y axis (Gaussian spread).
    noise_study : NoiseStudyResult or None
        The noise study of ``bf-noise/`` (None when it was not run or its waveform package is missing).
    systematics : Systematics or None
        The table of ``systematics/``.
    """

    index_path: str
    files: list[str]
    timings: dict[str, float]
    forecast: Forecast | None = None
    waterfalls: list[Waterfall] = field(default_factory=list)
    noise_study: NoiseStudyResult | None = None
    systematics: Systematics | None = None

    @property
    def out_dir(self) -> str:
        """The bundle's directory."""
        return os.path.dirname(self.index_path)

    @property
    def table(self) -> pd.DataFrame:
        """The forecast table of the bundle (``forecast/forecast.csv``)."""
        if self.forecast is None:
            raise AttributeError("a Report without its forecast has no table")
        return self.forecast.table

    def text(self) -> str:
        """``index.md``, the bundle's Markdown."""
        with open(self.index_path) as handle:
            return handle.read()

    def to_dict(self) -> dict[str, Any]:
        """Where the bundle is and what it took: ``index``, ``files``, ``timings``."""
        return {"index": self.index_path, "files": list(self.files), "timings": dict(self.timings)}


def _column_text(columns):
    """A column map as ``--columns`` writes it (the text as given, or a parsed map written back)."""
    if columns is None or isinstance(columns, str):
        return columns
    return ",".join(f"{name}={value}" for name, value in columns.items())


def run_report(out_dir: str | os.PathLike[str], models: ModelsSpec = None, grid: GridSpec = "default",
               years: Sequence[float] = (4, 10), universes: int = DEFAULT_UNIVERSES, seed: int = 0,
               bf_noise: str = "mean", points: tuple[int, int] = (61, 36), noise_study: bool = True,
               realisations: int = 5000, catalog: str | os.PathLike[str] | None = None,
               names: Sequence[str] | None = None, columns: str | Mapping[str, Any] | None = None,
               strict: bool = False, systematics: Sequence[GridSpec] | None = None,
               systematics_model: str | None = None, progress: Any = None) -> Report:
    """Write the science-report bundle into ``out_dir``: forecasts, waterfalls, detectability maps, tables,
    the noise study and, optionally, a systematics table, with an ``index.md`` that shows every file and the
    command that remakes it.

    >>> import memforecast as mf
    >>> rep = mf.run_report("report/", years=[4], universes=200, noise_study=False)
    >>> rep.table                # the forecast table of report/forecast/forecast.csv
    >>> print(rep.text())        # report/index.md

    Parameters
    ----------
    out_dir : str
        The bundle's directory (made if missing; files already there are replaced).
    models : list of memforecast.population.catalogs.PopulationModel, optional
        Models already read; default: read ``catalog`` (the shipped presets).
    grid : str, os.PathLike, SNRGrid or GridChoice
        ``"default"``, a registered name or a path (:func:`memforecast.commands.resolve_grid`).
    years : sequence of int
        Mission durations [yr] of the forecasts.
    universes, seed, bf_noise
        Forecast settings (:func:`memforecast.commands.run_forecasts`).
    points : (int, int)
        Points along mass and the other axis of each map.
    noise_study : bool
        Run the Bayes-factor noise study at the reference binary (needs pyseobnr; without it the index
        says it was skipped).
    realisations : int
        Noise realisations per distance of the noise study.
    catalog : str, optional
        Where the models come from (default: the shipped presets); the index names it.
    names : list of str, optional
        Models of ``catalog`` to read (default: all).
    columns : str or dict, optional
        Column map of the catalogue files (the text of ``--columns``, or
        :func:`memforecast.population.catalogs.parse_column_map`'s dict).
    strict : bool
        Refuse, instead of dropping and counting, events with unphysical values.
    systematics : list, optional
        Grids (names, paths, loaded grids or GridChoices) of a systematics section: the same universes on each
        (:func:`memforecast.commands.run_systematics`).
    systematics_model : str, optional
        The model of the systematics figure (default: the one whose P(max SNR_mem > 20) differs most).
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in stages (forecasts, maps, tables, bf-noise, systematics):
        ``set_description(name)`` as each starts, ``update(1)`` as it ends. The old ``progress(name)`` warns.

    Returns
    -------
    Report

    Raises
    ------
    InputError
        For a bad option (before any work), e.g. a ``systematics_model`` that is not one of the models.
    """
    from ..population.catalogs import parse_column_map
    from ..report import bundle

    check_name(out_dir, "out_dir", path=True)
    check_run_values(years, universes, seed, bf_noise, N_ORDERINGS)
    check_points(points)
    check_count(realisations, "realisations")
    column_map = parse_column_map(columns) if isinstance(columns, str) else columns
    models, root, years, _ = _population(models, catalog, names, column_map, strict, years, None, None)
    check_figure_model([m.name for m in models], systematics_model, "systematics_model")
    points = check_points(points)
    check_grid_spec(grid, "grid")
    choice = resolve_grid(grid)
    systematics = None if systematics is None else [resolve_grid(g) for g in systematics]
    os.makedirs(out_dir, exist_ok=True)
    run = _ReportRun(out_dir, bundle.Index(out_dir, choice.grid), models, choice, years, universes, seed, bf_noise,
                     points, realisations, catalog, root, column_map, strict, systematics_model,
                     # what the index's forecast command must repeat to redo the report's forecasts
                     {"model": names, "columns": _column_text(columns), "strict": strict})
    stages = {"forecasts": run.forecasts, "maps": run.waterfalls, "tables": run.tables}
    if noise_study:
        stages["bf-noise"] = run.noise
    if systematics is not None:
        stages["systematics"] = lambda: run.systematics_table(systematics)
    with as_progress(progress, total=len(stages), desc="report", unit="stage", legacy="name",
                     where="memforecast.run_report") as bar:
        timings, sections = _run_stages(stages, run, bar)
    index_path = os.path.join(out_dir, "index.md")
    with open(index_path, "w") as handle:
        handle.write(bundle.header(choice.grid, models, seed, catalog) + "\n" + "\n\n".join(sections) + "\n")
    results = run.results
    return Report(index_path, run.index.unique_files(), timings, results.get("forecast"),
                  results.get("waterfalls", []), results.get("noise_study"), results.get("systematics"))


@dataclass
class _ReportRun:
    """The settings a report's stages share, each stage a method that writes its files and returns its
    part of ``index.md``; the results behind them gather in ``results``."""

    out_dir: str | os.PathLike[str]
    index: Index
    models: list
    choice: object
    years: tuple
    universes: int
    seed: int
    bf_noise: str
    points: tuple
    realisations: int
    catalog: object
    root: object
    column_map: object
    strict: bool
    systematics_model: object
    command_options: dict
    results: dict = field(default_factory=dict)

    def forecasts(self):
        """``forecast/``: the forecasts of every model and duration (:func:`run_forecasts`)."""
        from ..report import bundle

        self.results["forecast"] = fc = run_forecasts(
            self.models, self.choice, self.years, self.universes, self.seed, self.bf_noise, N_ORDERINGS,
            catalog=self.root, columns=self.column_map, strict=self.strict)
        self.index.add(*fc.write(os.path.join(self.out_dir, bundle.FORECAST_DIR)))
        return bundle.forecast_section(self.index, fc.table, self.models, self.years, self.universes, self.seed,
                                       self.bf_noise, self.catalog, self.command_options)

    def waterfalls(self):
        """``waterfalls/`` and ``detectability/``: one plane per y axis (:func:`run_waterfall`)."""
        from ..report import bundle

        self.results["waterfalls"] = planes = [
            run_waterfall(y, grid=self.choice, points=self.points, bf_noise="gaussian") for y in Y_AXES]
        return bundle.map_sections(self.index, self.choice.grid, planes, self.points)

    def tables(self):
        """``tables/``: the threshold and precision tables of ``memforecast thresholds``."""
        from ..report import bundle

        return bundle.tables_section(self.index, [run_thresholds(model) for model in bundle.DETECTABILITY_MODELS])

    def noise(self):
        """``bf-noise/``: the noise study at the reference binary; (section, result or None)."""
        from ..report import bundle

        try:
            result = run_noise_study(**REFERENCE_BINARY, realisations=self.realisations, seed=self.seed)
        except ImportError as error:
            return bundle.noise_study_skipped(error), None
        return bundle.noise_study_section(self.index, result, self.realisations, self.seed, DEFAULT_MODEL), result

    def systematics_table(self, grids):
        """``systematics/``: the same universes on each of ``grids`` (:func:`run_systematics`)."""
        from ..report import bundle

        found = run_systematics(grids, self.models, self.years, self.universes, self.seed, self.bf_noise,
                                N_ORDERINGS, catalog=self.root, columns=self.column_map, strict=self.strict)
        # the report's systematics.json records the settings the section's command line repeats
        found = self.results["systematics"] = replace(found, options={
            "years": list(self.years), "universes": self.universes, "seed": self.seed, "bf_noise": self.bf_noise,
            "grids": list(found.run.labels)})
        model = self.systematics_model or default_figure_model(found.run)
        paths, _ = found.write(os.path.join(self.out_dir, "systematics"), model)
        return bundle.systematics_section(self.index, found.run, paths, model, self.years, self.universes,
                                          self.seed, self.bf_noise)


def _run_stages(stages, run, progress):
    """Run the report's stages in order, the background ones in a second process beside the others, each
    reported to ``progress`` (a :class:`memforecast.runtime.progress.Progress`); returns (seconds per stage,
    the index sections in order)."""
    # the noise study (single-threaded waveform code) runs in a second process beside the others
    beside = ProcessExecutor()
    background = {name: _start_stage(run.index, stages[name], beside) for name in BACKGROUND_STAGES
                  if name in stages and beside.forks(2)}
    for name in background:
        progress.set_description(f"{name} (in a second process)")
    timings, sections = {}, []
    for name, run_stage in stages.items():
        if name in background:
            [((text, run.results["noise_study"]), files, timings[name])] = background[name].results()
            run.index.add(*files)
            sections.append(text)
            progress.update(1)
            continue
        progress.set_description(name)
        start = time.perf_counter()
        text = run_stage()
        if name == "bf-noise":
            text, run.results["noise_study"] = text
        sections.append(text)
        timings[name] = time.perf_counter() - start
        progress.update(1)
    return timings, sections


def _start_stage(index, run_stage, executor):
    """Start ``run_stage`` on ``executor`` (a forked process); its one result is (its return value, files it added,
    seconds).

    The index's file list is the child's copy, so the files come back with the text and the caller
    adds them when the stage's turn comes: the index is the same as a serial run's.
    """
    def job():
        start = time.perf_counter()
        before = len(index.files)
        value = run_stage()
        return value, index.files[before:], time.perf_counter() - start

    return executor.start([(job,)])
