"""Population forecasts and the systematics table: what ``memforecast forecast`` runs (docs/design.md §4).

:func:`run_forecasts` reads the models and the grid it is given by name (or takes them loaded),
runs the universes (:func:`memforecast.population.forecast.run_forecasts`) and returns a :class:`Forecast`:
its tables as pandas DataFrames, its figures as matplotlib Figures, and :meth:`Forecast.write`,
which writes exactly the files of ``memforecast forecast --out DIR``.  :func:`run_systematics`
does the same for several grids on the same universes.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeAlias

from ..population.stats import N_ORDERINGS
from ..population.universes import DEFAULT_UNIVERSES, check_chunk
from .grids import check_grid_spec, resolve_grid
from ..errors import InputError
from ..physics.gaps import GapSetting, gap_setting
from ..physics.params import check_name
from ..population.estimate import forecast_cost, model_events
from ..population.forecast import available_memory_bytes, check_durations, check_run_values, run_forecasts as forecast_models
from ..population.systematics import run_systematics as systematics_run
from ..report import figures, tables
from ..report.outputs import write_forecast
from ..report.systematics_outputs import systematics_frame, write_systematics
from ..runtime.progress import as_progress

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ..population.catalogs import PopulationModel
    from ..population.forecast import ForecastResult, ForecastRun
    from ..population.systematics import SystematicsRun
    from .grids import GridChoice, GridSpec

    #: What a ``models`` parameter takes: population models (a ``ModelList``), or None for those of ``catalog``.
    ModelsSpec: TypeAlias = "Sequence[PopulationModel] | None"


def _population(models, catalog, names, columns, strict, years, gaps, duty_cycle):
    """What a run forecasts, checked before any work: ``(models, catalogue root, sorted durations, gap setting)``."""
    from ..population.catalogs import default_catalog_root, load_models

    setting = _gap_setting(gaps, duty_cycle)
    if models is not None:
        root = getattr(models, "root", catalog)
    else:
        root = catalog or default_catalog_root()
        models = load_models(root, names=names, columns=columns, strict=strict)
    years = sorted(set([years] if isinstance(years, int) else years))
    check_durations(models, years)
    return models, root, years, setting


#: Bounds of a run's universes and mission years (docs/usage.md, "Output directories, interruptions and checks
#: before any work"): beyond them a run is a mistake (a LISA mission of a century) or cannot be held (10^7
#: universes of 1000 events each).
UNIVERSES_RANGE = (1, 10_000_000)
YEARS_RANGE = (1, 100)
"""Bounds of ``years``, each duration in years (the comment above)."""


def check_run_bounds(universes, years):
    """Refuse ``universes`` outside :data:`UNIVERSES_RANGE` or ``years`` (one or several durations) outside
    :data:`YEARS_RANGE` with :class:`~memforecast.errors.InputError` naming the parameter, before any work."""
    low, high = UNIVERSES_RANGE
    if not low <= universes <= high:
        raise InputError(f"`universes={universes}`: give {low} to {high:,} universes (1000 is the paper's)",
                         parameter="universes")
    low, high = YEARS_RANGE
    bad_years = [y for y in (years if isinstance(years, (list, tuple)) else [years]) if not low <= y <= high]
    if bad_years:
        raise InputError(f"`years={' '.join(map(str, bad_years))}`: give whole mission years from {low} to {high}",
                         parameter="years")


def check_run_size(models, grid, years, universes, n_grids=1, chunk=None):
    """What a run will cost (:func:`memforecast.population.estimate.forecast_cost`), refused when its memory
    estimate passes the available memory.

    Parameters
    ----------
    models : sequence of memforecast.population.catalogs.PopulationModel
        The models the run forecasts.
    grid : memforecast.grid.SNRGrid
        The (first) grid it runs on.
    years : sequence of int
        Its durations.
    universes : int
        Universes per model and duration.
    n_grids : int
        Grids the same universes run on (a systematics table).
    chunk : int, optional
        Events prepared and evaluated at once (:func:`run_forecasts`).

    Returns
    -------
    cost : dict
        :func:`memforecast.population.estimate.forecast_cost` (``draws``, ``memory_bytes``, ``seconds``, ...).
    size : str
        The run's size in words (``"2.3e+06 event draws over 8 model(s) x 1 duration(s) x 1000 universes
        (76,900 catalogue events)"``).

    Raises
    ------
    memforecast.errors.InputError
        The memory estimate passes the available memory; the message says how many ``universes`` fit.
    """
    in_grid = [model_events(m, grid) for m in models]
    cost = forecast_cost(models, grid, years, universes, n_grids, in_grid=in_grid, chunk=chunk)
    available = available_memory_bytes()
    size = (f"{cost['draws']:.3g} event draws over {len(models)} model(s) x {len(years)} duration(s) x "
            f"{universes} universes" + (f" x {n_grids} grids" if n_grids > 1 else "")
            + f" ({cost['events']:,} catalogue events)")
    if available is not None and cost["memory_bytes"] > available:
        fit = _universes_within(models, grid, years, n_grids, in_grid, 0.8 * available, chunk)
        way_out = (f"give fewer `universes` (about {fit}), fewer models or fewer `years`" if fit else
                   "even 1 universe does not fit: split the catalogue's files into smaller ones or fewer models")
        raise InputError(f"`universes={universes}`: {size} need about {cost['memory_bytes'] / 1e9:.1f} GB of memory "
                         f"and {available / 1e9:.1f} GB are available; {way_out}, or run on a machine with more "
                         "memory", parameter=("universes", "years"))
    return cost, size


def _universes_within(models, grid, years, n_grids, in_grid, budget_bytes, chunk=None):
    """The most universes whose memory estimate fits ``budget_bytes`` (0: not even one)."""
    def fits(n):
        return forecast_cost(models, grid, years, n, n_grids, in_grid=in_grid, chunk=chunk)["memory_bytes"] <= budget_bytes

    if not fits(1):
        return 0
    low, high = 1, 2
    while fits(high) and high < UNIVERSES_RANGE[1]:
        low, high = high, 2 * high
    while high - low > 1:
        middle = (low + high) // 2
        low, high = (middle, high) if fits(middle) else (low, middle)
    return low


#: A catalogue of more bytes than this is sized from its files' metadata before it is read
#: (:func:`check_catalogue_size`); below it, its events are read first (a second or so) and counted exactly.
SIZE_CHECK_BYTES = 16 * 2 ** 20
#: The chunk a refusal suggests (``--chunk``) when the run fits with it and not with its own.
SMALL_CHUNK = 5_000


def check_catalogue_size(root, names, columns, grid, years, universes, n_grids=1, chunk=None):
    """Refuse, before any event is read, a run whose catalogue will not fit this machine's memory.

    The estimate is :func:`memforecast.population.estimate.catalogue_cost` of the files' sizes
    (:func:`memforecast.population.catalogs.sizes.catalogue_sizes`: Parquet footers, HDF5 shapes, text sizes),
    every event counted as on the grid; a catalogue of at most :data:`SIZE_CHECK_BYTES` bytes is left to
    :func:`check_run_size` after its read.

    Returns
    -------
    dict or None
        The estimate (None: the catalogue is small enough to be read first).

    Raises
    ------
    memforecast.errors.InputError
        In one line: the estimate, the memory available and the ways out (fewer ``universes``, a smaller
        ``chunk``, a machine with more memory).
    """
    from ..population.catalogs.sizes import catalogue_bytes, catalogue_sizes
    from ..population.estimate import catalogue_cost

    if catalogue_bytes(root, names) <= SIZE_CHECK_BYTES:
        return None
    sizes = catalogue_sizes(root, names, columns)
    cost = catalogue_cost(sizes, grid, years, universes, n_grids, chunk)
    available = available_memory_bytes()
    if available is None or cost["memory_bytes"] <= available:
        return cost
    in_grid = [size.rows for size in sizes]
    fit = _universes_within(sizes, grid, years, n_grids, in_grid, 0.8 * available, chunk)
    ways = [f"fewer `universes` (about {fit})" if fit else "fewer models or smaller catalogue files"]
    if (chunk is None or chunk > SMALL_CHUNK) and catalogue_cost(sizes, grid, years, universes, n_grids,
                                                                 SMALL_CHUNK)["memory_bytes"] <= 0.8 * available:
        ways.append(f"`chunk={SMALL_CHUNK}` (events prepared at once)")
    events = sum(size.n_read for size in sizes)
    raise InputError(f"`universes={universes}`: {len(sizes)} model(s) of {events:,} catalogue events (counted from "
                     f"the files, not read) x {len(years)} duration(s) need about {cost['memory_bytes'] / 1e9:.1f} GB "
                     f"of memory and {available / 1e9:.1f} GB are available; nothing was read: give "
                     f"{' or '.join(ways)}, or run on a machine with more memory",
                     parameter=("universes", "chunk"))


def estimate_forecast(years: Sequence[float] = (4,), universes: int = DEFAULT_UNIVERSES,
                      catalog: str | os.PathLike[str] | None = None, grid: GridSpec = "default",
                      models: ModelsSpec = None, names: Sequence[str] | None = None,
                      columns: str | Mapping[str, Any] | None = None, strict: bool = False,
                      chunk: int | None = None) -> dict[str, Any]:
    """What a forecast with these arguments will cost, before any of its work.

    What :func:`run_forecasts` with the same arguments will need. The estimate the command line prints and refuses too-large runs with
    (:func:`memforecast.population.estimate.forecast_cost`; docs/usage.md, "The estimate"): the
    event draws, the peak memory of the largest process and the wall time on this machine's cores.

    >>> mf.estimate_forecast(years=[4, 10], universes=5000)["memory_bytes"] / 1e9   # GB

    Parameters
    ----------
    years : sequence of int
        Mission durations [yr] (a single number is one duration).
    universes : int
        Universes per model and duration.
    catalog : str or os.PathLike, optional
        A model directory or a directory of model directories (default: the shipped presets).  One of at
        most :data:`SIZE_CHECK_BYTES` bytes is read, as a forecast reads it, to count its events on the grid;
        a larger one is not read: its events are counted from its files (Parquet footers, HDF5 shapes, text
        sizes; :func:`memforecast.population.catalogs.sizes.catalogue_sizes`), every one as on the grid (an
        upper bound), the estimate ``memforecast forecast`` refuses a run with before reading it.
    grid : str, os.PathLike or SNRGrid
        The grid (:func:`memforecast.commands.load_grid`).
    models, names, columns, strict, chunk
        As :func:`run_forecasts`.

    Returns
    -------
    dict
        ``draws`` (event draws), ``memory_bytes`` (peak resident memory [bytes]), ``seconds`` (wall
        time [s]), ``events`` (events read), ``events_in_grid``, ``stage_seconds`` (per stage, the
        names of ``memforecast forecast``'s "time per stage"), ``memory_parts``, ``processes``, ``threads``,
        ``source`` (``"events"``: the events read; ``"sizes"``: counted from the files).
    """
    years_list = check_run_values(years, universes, 0, "mean", N_ORDERINGS)
    check_run_bounds(universes, list(years_list))
    chunk = check_chunk(chunk)
    check_grid_spec(grid, "grid")
    check_name(catalog, "catalog", path=True, optional=True)
    if models is None:
        from ..population.catalogs import default_catalog_root, parse_column_map
        from ..population.catalogs.sizes import catalogue_bytes, catalogue_sizes
        from ..population.estimate import catalogue_cost

        root = catalog or default_catalog_root()
        if catalogue_bytes(root, names) > SIZE_CHECK_BYTES:
            mapping = parse_column_map(columns) if isinstance(columns, str) else columns
            return catalogue_cost(catalogue_sizes(root, names, mapping), resolve_grid(grid).grid,
                                  sorted(set(years_list)), universes, chunk=chunk)
    models, _, years_list, _ = _population(models, catalog, names, columns, strict, list(years_list), None, None)
    return {**forecast_cost(models, resolve_grid(grid).grid, years_list, universes, chunk=chunk), "source": "events"}


def forecast_options(models, root, columns, strict, years, universes, seed, bf_noise, orderings, grid_provenance,
                     gaps=None):
    """The options a forecast records in forecast.json (``options``); the same for every caller."""
    return {"catalog": root, "catalog_not_read": dict(getattr(models, "skipped", {})),
            "models": [m.name for m in models], "columns": columns, "strict": strict, "years": years,
            "universes": universes, "seed": seed, "bf_noise": bf_noise, "orderings": orderings,
            "grid": grid_provenance, **({} if gaps is None else {"gaps": gaps.to_dict()})}


def _gap_setting(gaps, duty_cycle):
    if isinstance(gaps, GapSetting):
        if duty_cycle is not None:
            from ..errors import InputError

            raise InputError("give either a GapSetting or a duty cycle, not both")
        return gaps
    return gap_setting(gaps, duty_cycle)


@dataclass
class Forecast:
    """A population forecast: every model and duration on one grid.

    Attributes
    ----------
    run : memforecast.population.forecast.ForecastRun
        The per-model results (``run.results``) and the time per stage.
    grid : GridChoice
        The grid, its label and provenance.
    models : list of memforecast.population.catalogs.PopulationModel
    options : dict
        What ``forecast.json`` records under ``options``.
    """

    run: ForecastRun
    grid: GridChoice
    models: Sequence[PopulationModel]
    options: dict[str, Any]
    _frames: dict[str, pd.DataFrame] = field(default_factory=dict, repr=False)

    @property
    def results(self) -> list[ForecastResult]:
        """The :class:`memforecast.population.forecast.ForecastResult` of each model and duration."""
        return self.run.results

    def _frame(self, name):
        if name not in self._frames:
            make = {"summary": tables.summary_frame, "p_max": tables.p_max_frame, "universes": tables.universes_frame}
            self._frames[name] = make[name](self.results)
        return self._frames[name]

    @property
    def table(self) -> pd.DataFrame:
        """The paper-style table (``forecast.csv``): one row per model and duration, units in the column names."""
        return self._frame("summary")

    @property
    def p_max(self) -> pd.DataFrame:
        """P(max SNR_mem > x) per model, duration and x (``p_max_snr_mem.csv``)."""
        return self._frame("p_max")

    @property
    def universes(self) -> pd.DataFrame:
        """The per-universe values behind every statistic (``universes.parquet``)."""
        return self._frame("universes")

    def text(self) -> str:
        """The table as the terminal shows it."""
        return tables.text_table(self.table)

    def plot(self, kind: str = "p_max", years: Sequence[float] | None = None) -> Figure:
        """A figure of the forecast.

        Parameters
        ----------
        kind : {"p_max", "counts"}
            P(max SNR_mem > x) curves (one panel per duration), or histograms of the loud-memory
            counts over universes (one panel per model) for ``years``.
        years : int, optional
            The duration of ``"counts"`` (default: the shortest).

        Returns
        -------
        matplotlib.figure.Figure
        """
        if kind == "p_max":
            return figures.p_max_figure(self.results)
        if kind == "counts":
            durations = sorted({r.years for r in self.results})
            years = durations[0] if years is None else years
            if years not in durations:
                raise InputError(f"no {years}-year forecast in this run; durations: {durations}")
            return figures.memory_count_figure(self.results, years)
        raise InputError(f"kind={kind!r}: use 'p_max' or 'counts'")

    def write(self, out_dir: str | os.PathLike[str]) -> list[str]:
        """Write the tables, figures and JSON record into ``out_dir`` (those of ``memforecast forecast --out``).

        Returns
        -------
        list of str
            The paths written.
        """
        paths, _ = write_forecast(self.run, out_dir, self.options)
        return paths


def run_forecasts(models: ModelsSpec = None, grid: GridSpec = "default", years: Sequence[float] = (4,),
                  universes: int = DEFAULT_UNIVERSES, seed: int = 0, bf_noise: str = "mean", orderings: int = N_ORDERINGS,
                  gaps: Any = None, duty_cycle: float | None = None, catalog: str | os.PathLike[str] | None = None,
                  names: Sequence[str] | None = None, columns: str | Mapping[str, Any] | None = None,
                  strict: bool = False, progress: Any = None, while_waiting: Callable[[], Any] | None = None,
                  executor: Any = None, chunk: int | None = None) -> Forecast:
    """Forecast how many mergers LISA observes with a detectable memory, for population models on a grid.

    For each model and duration, ``universes`` mission realisations are drawn from the model's
    1-year catalogue files (docs/physics.md §11); each event's SNRs come from the grid and its
    memory Bayes factor from the paper's noise model.  The same inputs and seed give the same
    numbers on every machine (docs/reproducibility.md).

    >>> import memforecast as mf
    >>> fc = mf.run_forecasts(years=[4, 10])      # the shipped synthetic presets on the default grid
    >>> fc.table                                  # detected, N(SNR_mem > 3), > 5, N_det, P(max > x), ...
    >>> fc.plot()                                 # P(max SNR_mem > x) curves
    >>> fc.write("forecast/")                     # the files of `memforecast forecast --out forecast/`

    Parameters
    ----------
    models : list of memforecast.population.catalogs.PopulationModel, optional
        Models already read (:func:`memforecast.population.catalogs.load_models`); default: read ``catalog``.
    grid : str, os.PathLike or SNRGrid
        ``"default"``, a registered name or a path (:func:`memforecast.commands.load_grid`).
    years : sequence of int
        Mission durations [yr], whole years from 1 to 100.
    universes : int
        Universes per model and duration (the paper: 1000).
    seed : int
        Seed of every random stream (each model's stream is keyed by its name and the duration).
    bf_noise : {"mean", "gaussian", "paper"}
        The dispersion of log10 B about its mean (:data:`memforecast.population.stats.BF_NOISE_MODELS`;
        docs/physics.md §9): none, Gaussian noise, or the paper's spread.
    orderings : int
        Random orderings of the detected events per universe, for N_det (log10 B > 2).
    gaps : str, os.PathLike or memforecast.physics.gaps.GapSetting, optional
        Data gaps: a named gap model (``"lisa-gap-realistic"``) or a file of gaps (docs/gaps.md).
    duty_cycle : float, optional
        Random gaps scaled to this duty cycle instead (e.g. 0.75).
    catalog : str, optional
        A model directory or a directory of model directories (default: the shipped presets).
    names : list of str, optional
        Models of ``catalog`` to forecast (default: all).
    columns : dict, optional
        Column map of the catalogue files (:func:`memforecast.population.catalogs.parse_column_map`).
    strict : bool
        Refuse, instead of dropping and counting, events with unphysical values.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") ``update(n)`` in universes, summing to ``len(models) * len(years) *
        universes``. The old ``progress(n, label)`` warns.
    while_waiting : callable, optional
        Run once while the models' processes work.
    executor : object with a ``.map``, optional
        Where the models are forecast (:func:`memforecast.runtime.executors.as_executor`: a
        ``concurrent.futures`` executor, a ``dask.distributed.Client``, a ``multiprocessing.Pool``;
        default: forked processes); the numbers do not depend on it.
    chunk : int, optional
        Events prepared and evaluated at once (``--chunk``; default 50,000): a smaller chunk holds less
        memory (docs/usage.md, "Large catalogues"); the numbers do not depend on it, bit for bit.

    Returns
    -------
    Forecast
    """
    check_run_values(years, universes, seed, bf_noise, orderings)  # before any reading
    chunk = check_chunk(chunk)
    check_grid_spec(grid, "grid")
    models, root, years, setting = _population(models, catalog, names, columns, strict, years, gaps, duty_cycle)
    choice = resolve_grid(grid)
    with as_progress(progress, desc="forecast", unit="universe", legacy="n, label",
                     where="memforecast.run_forecasts") as bar:
        run = forecast_models(models, choice.grid, years, universes, seed, bf_noise, orderings, progress=bar,
                              while_waiting=while_waiting, gaps=setting, executor=executor, chunk=chunk)
    options = forecast_options(models, root, columns, strict, years, universes, seed, bf_noise, orderings,
                               choice.provenance, setting)
    return Forecast(run, choice, models, options)


@dataclass
class Systematics:
    """The same universes on several grids, side by side (the systematics table).

    Attributes
    ----------
    run : memforecast.population.systematics.SystematicsRun
    grids : list of GridChoice
    models : list
    options : dict
        What ``systematics.json`` records under ``options``.
    """

    run: SystematicsRun
    grids: list[GridChoice]
    models: Sequence[PopulationModel]
    options: dict[str, Any]

    @property
    def table(self) -> pd.DataFrame:
        """One row per model, duration and quantity, one column per grid (``systematics.csv``)."""
        return systematics_frame(self.run)

    def write(self, out_dir: str | os.PathLike[str], figure_model: str | None = None) -> tuple[list[str], str]:
        """Write the systematics files into ``out_dir`` (those of ``memforecast forecast --grid A --grid B --out``).

        Parameters
        ----------
        out_dir : str
        figure_model : str, optional
            The model of the P(max SNR_mem > x) figure (default: the one whose P(max SNR_mem > 20)
            differs most between the grids); a name that is not a model of the run raises
            :class:`~memforecast.errors.InputError` before anything is written.

        Returns
        -------
        paths : list of str
        text : str
            The table as the terminal shows it.
        """
        paths, text, _ = write_systematics(self.run, out_dir, self.options, figure_model)
        return paths, text


def run_systematics(grids: Sequence[GridSpec], models: ModelsSpec = None, years: Sequence[float] = (4,),
                    universes: int = DEFAULT_UNIVERSES, seed: int = 0, bf_noise: str = "mean",
                    orderings: int = N_ORDERINGS, gaps: Any = None, duty_cycle: float | None = None,
                    catalog: str | os.PathLike[str] | None = None, names: Sequence[str] | None = None,
                    columns: str | Mapping[str, Any] | None = None, strict: bool = False,
                    progress: Any = None, executor: Any = None, chunk: int | None = None) -> Systematics:
    """Run the same forecasts on several grids: the systematics table of waveform, noise and grid choices.

    >>> sys_ = mf.run_systematics(["default", "modes-22"])
    >>> sys_.table

    Parameters
    ----------
    grids : list
        Two or more grids (names, paths or loaded grids); the first is the reference. With ``gaps``
        (or ``duty_cycle``) the first grid runs once more with them, as one more column.
    models, years, universes, seed, bf_noise, orderings, gaps, duty_cycle, catalog, names, columns, strict, progress,
    executor, chunk
        As :func:`run_forecasts` (``progress``: one count over every grid's universes).

    Returns
    -------
    Systematics
    """
    check_run_values(years, universes, seed, bf_noise, orderings)  # before any reading
    chunk = check_chunk(chunk)
    if not isinstance(grids, (list, tuple)):
        raise InputError(f"`grids` must be a list of grids (names, paths or loaded grids), got "
                         f"{type(grids).__name__} {grids!r}", parameter="grids")
    for g in grids:
        check_grid_spec(g, "grids")
    models, root, years, setting = _population(models, catalog, names, columns, strict, years, gaps, duty_cycle)
    choices = [resolve_grid(g) for g in grids]
    with as_progress(progress, desc="systematics", unit="universe", legacy="n, label",
                     where="memforecast.run_systematics") as bar:
        srun = systematics_run(models, [c.grid for c in choices], [c.label for c in choices],
                               [c.provenance for c in choices], years, universes, seed, bf_noise, orderings,
                               progress=bar, gaps=setting, executor=executor, chunk=chunk)
    options = {**forecast_options(models, root, columns, strict, years, universes, seed, bf_noise, orderings,
                                  None, setting), "grids": list(srun.labels)}
    del options["grid"]  # one per grid, in "grids" and systematics.json's own grid records
    return Systematics(srun, choices, models, options)
