"""The forecast of population models: universes -> per-universe statistics -> summaries.

:func:`run_forecasts` is what ``memforecast forecast`` runs: for each model, its events
are prepared once on the grid, then for each duration its universes are simulated
(:mod:`memforecast.population.universes`) and summarised (:mod:`memforecast.population.stats`).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field, replace

from . import stats
from .universes import DEFAULT_UNIVERSES, DrawChunk, check_chunk, prepare_population, simulate, simulate_streamed
from ..errors import InputError, MemforecastWarning, whole_number
from ..runtime.moved import renamed
from ..physics.params import check_seed, distance_from_redshift_table
from ..runtime import executors, threads
from ..runtime.executors import ProcessExecutor
from ..runtime.progress import as_progress
from ..runtime.resources import COMPILE_SECONDS, numba_cache_location  # noqa: F401  (COMPILE_SECONDS: its old place)

#: Durations of the paper's forecasts [yr].
DEFAULT_YEARS = (4,)


@dataclass
class ForecastResult:
    """One model's forecast for one duration.

    Attributes
    ----------
    population : memforecast.population.universes.PopulationEvents
    years, n_universes, seed : int
    bf_noise : str
    per_universe : dict of ndarray
        Per-universe values (:func:`memforecast.population.stats.summarise_batch`).
    summary : dict
        Over-universe statistics (:func:`memforecast.population.stats.summarise`).
    gaps : memforecast.physics.gaps.GapSetting, optional
        The data gaps applied (None: none, the paper's convention).
    """

    population: object
    years: int
    n_universes: int
    seed: int
    bf_noise: str
    per_universe: dict
    summary: dict
    gaps: object = None

    @property
    def model(self):
        return self.population.model


@dataclass
class ForecastRun:
    """All forecasts of one run, with the time spent per stage [s]."""

    results: list
    grid: object
    timings: dict = field(default_factory=dict)


def check_durations(models, years):
    """Refuse, before any work, a duration longer than a model's number of 1-year files."""
    short = [(m.name, m.n_files) for m in models for y in years if y > m.n_files]
    if short:
        details = ", ".join(f"{name} has {n}" for name, n in sorted(set(short)))
        raise InputError(f"a {max(years)}-year forecast needs that many distinct 1-year files per model; "
                         f"{details}: add files or forecast fewer years")


def check_run_values(years, universes, seed, bf_noise, orderings):
    """The run values of the Python API, refused before any work (as the command line's are).

    Returns
    -------
    tuple of int
        The durations (a single number is one duration).

    Raises
    ------
    InputError
        Naming the parameter as the caller typed it (``parameter=``): a duration, ``universes``
        or ``orderings`` that is not a whole number >= 1, a seed outside numpy's range, an
        unknown ``bf_noise``.
    """
    if isinstance(years, (int, float)) and not isinstance(years, bool):
        years = (years,)
    years = tuple(whole_number(y, "years", parameter=True) for y in years)
    if not years:
        raise InputError("`years` is empty; give at least one mission duration, e.g. [4]", parameter="years")
    whole_number(universes, "universes", parameter=True)
    whole_number(orderings, "orderings", parameter=True)
    check_seed(seed)
    if bf_noise not in stats.BF_NOISE_MODELS:
        raise InputError(f"unknown `bf_noise={bf_noise!r}`; choose one of {stats.BF_NOISE_MODELS}",
                         parameter="bf_noise")
    return years


@renamed(n_universes="universes", n_orderings="orderings")
def forecast_model(population, grid, years, universes=DEFAULT_UNIVERSES, seed=0, bf_noise="mean",
                   orderings=stats.N_ORDERINGS, progress=None, timings=None, gaps=None, chunk=None):
    """Simulate and summarise the universes of one prepared model for one duration.

    Parameters
    ----------
    population : memforecast.population.universes.PopulationEvents
    grid : memforecast.grid.SNRGrid
    years, universes, seed : int
    bf_noise : {"mean", "gaussian", "paper"}
    orderings : int
        Random orderings per universe for the cumulative Bayes factor.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") ``update(n)`` with the universes of each finished batch. The old
        ``progress(n)`` warns.
    timings : dict, optional
        Accumulates seconds per stage (``draws``, ``evaluate``, ``stats``).
    gaps : memforecast.physics.gaps.GapSetting, optional
        Data gaps (:func:`memforecast.physics.gaps.gap_setting`); default none (the paper's convention).
    chunk : int, optional
        Events prepared and evaluated at once (:func:`memforecast.population.universes.check_chunk`; default
        :data:`memforecast.population.universes.PREPARE_CHUNK`); no number depends on it.

    Returns
    -------
    ForecastResult
    """
    (years,) = check_run_values([years], universes, seed, bf_noise, orderings)
    chunk = check_chunk(chunk)
    timings = {} if timings is None else timings
    summaries = []
    with as_progress(progress, total=universes, desc=f"{population.model.name} {years} yr", unit="universe",
                     legacy="n", where="memforecast.population.forecast.forecast_model") as bar:
        if gaps is None:  # streamed: no batch's draws are held beyond the chunk they are evaluated in
            counter = stats.StreamedStatistics(universes, population.mass_msun, bf_noise, orderings)
            for item in simulate_streamed(population, grid, years, universes, seed, timings=timings, chunk=chunk):
                start = time.perf_counter()
                if isinstance(item, DrawChunk):
                    counter.add(item)
                else:
                    for b, first, n, stats_seed in item:
                        summaries.append(counter.finish(b, first, n, stats_seed))
                        bar.update(n)
                timings["stats"] = timings.get("stats", 0.0) + time.perf_counter() - start
        else:
            for batch in simulate(population, grid, years, universes, seed, timings=timings, gaps=gaps, chunk=chunk):
                start = time.perf_counter()
                summaries.append(stats.summarise_batch(batch, population.mass_msun, bf_noise, orderings))
                timings["stats"] = timings.get("stats", 0.0) + time.perf_counter() - start
                bar.update(batch.n_universes)
    start = time.perf_counter()
    per_universe = stats.concatenate_batches(summaries)
    summary = stats.summarise(per_universe)
    timings["stats"] = timings.get("stats", 0.0) + time.perf_counter() - start
    return ForecastResult(population=population, years=int(years), n_universes=int(universes), seed=int(seed),
                          bf_noise=bf_noise, per_universe=per_universe, summary=summary, gaps=gaps)


def _process_executor(processes):
    return ProcessExecutor(processes)


@renamed(years_list="years", n_universes="universes", n_orderings="orderings",
         processes=("executor", _process_executor, "executor=memforecast.runtime.executors.ProcessExecutor(n)"))
def run_forecasts(models, grid, years=DEFAULT_YEARS, universes=DEFAULT_UNIVERSES, seed=0, bf_noise="mean",
                  orderings=stats.N_ORDERINGS, progress=None, executor=None, while_waiting=None, gaps=None,
                  chunk=None):
    """Forecasts of several models and durations on one grid.

    Parameters
    ----------
    models : list of memforecast.population.catalogs.PopulationModel
    grid : memforecast.grid.SNRGrid
    years : sequence of int, or int
        Mission durations (whole years); refused with their values by :func:`check_run_values`.
    universes, seed, bf_noise, orderings
        See :func:`forecast_model`.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") ``update(n)`` with the universes of each finished batch (of each
        model, when the models run in other processes), summing to ``len(models) * len(years) *
        universes``; ``set_description("<model> <years> yr")``. The old ``progress(n, label)`` warns.
    executor : object with a ``.map``, optional
        Where the models are forecast, one job each (:func:`memforecast.runtime.executors.as_executor`:
        a ``concurrent.futures`` executor, a ``dask.distributed.Client``, ``multiprocessing.Pool``).
        Default: a :class:`~memforecast.runtime.executors.ProcessExecutor`, each model in a forked
        process with its share of the lookup threads, when there are several models and the
        platform forks; else every model here. Every model's universes, draws and results are the
        same whichever executor computes them (``processes=n``, the old spelling, is
        ``ProcessExecutor(n)``).
    while_waiting : callable, optional
        Run here once while the models' processes work (e.g. setting up the figure drawing).
    gaps : memforecast.physics.gaps.GapSetting, optional
        Data gaps (:func:`forecast_model`); the grid must store its segments' bounds.
    chunk : int, optional
        Events prepared and evaluated at once (:func:`forecast_model`); no number depends on it.

    Returns
    -------
    ForecastRun
        Results ordered model by model, duration by duration.
    """
    years = check_run_values(years, universes, seed, bf_noise, orderings)
    chunk = check_chunk(chunk)
    if not models:
        raise InputError("no models to forecast; give a list of models, e.g. memforecast.population.catalogs.load_models()")
    check_durations(models, years)
    if gaps is not None:
        grid.segment_bounds_s([1e6], [1.0], [0.0], [0.0])  # a grid without segment bounds stops here, by name
    noise = grid.meta.get("noise", {})
    for duration in years:
        if noise.get("galactic") and float(noise.get("observation_years", duration)) != float(duration):
            warnings.warn(f"the grid's Galactic confusion noise is for {noise['observation_years']} years of "
                          f"observation; this forecast is for {duration} years", MemforecastWarning, stacklevel=2)
    executor = executors.as_executor(executor, default=executors.ProcessExecutor)
    with as_progress(progress, total=len(models) * len(years) * universes, desc="forecast", unit="universe",
                     legacy="n, label", where="memforecast.population.forecast.run_forecasts") as bar:
        outcomes = _run_models(models, grid, years, universes, seed, bf_noise, orderings, bar, executor,
                               while_waiting, gaps, chunk)
    results, timings = [], {}
    for model_results, model_timings in outcomes:
        results.extend(model_results)
        for key, seconds in model_timings.items():
            timings[key] = timings.get(key, 0.0) + seconds
    return ForecastRun(results=results, grid=grid, timings=timings)


def _run_models(models, grid, years, universes, seed, bf_noise, orderings, progress, executor, while_waiting, gaps,
               chunk=None):
    """Each model's ``(results, timings)`` (:func:`_model_forecasts`), in the models' order, on ``executor``."""
    forked = isinstance(executor, executors.ProcessExecutor)
    processes = min(executor.workers, len(models)) if forked else None
    if isinstance(executor, executors.SerialExecutor) or forked and not executor.forks(len(models)):
        outcomes = [_model_forecasts(model, grid, years, universes, seed, bf_noise, orderings, progress,
                                     gaps=gaps, chunk=chunk) for model in models]
    else:
        if forked:
            _load_compiled_code(grid)
        # largest models first, so that the last one to finish is a small one
        order = sorted(range(len(models)), key=lambda i: -models[i].n_read)
        share = max(1, threads.get_threads() // processes) if forked else None  # a forked process's lookup threads
        jobs = [(_model_forecasts, models[i], grid, years, universes, seed, bf_noise, orderings, None, share,
                 gaps, chunk) for i in order]

        def done(number, outcome):
            for result in outcome[0]:
                progress.set_description(f"{result.model.name} {result.years} yr")
                progress.update(result.n_universes)

        outcomes = [None] * len(models)
        for i, outcome in zip(order, executor.run(jobs, on_result=done, while_waiting=while_waiting)):
            outcomes[i] = outcome
    return outcomes


def _load_compiled_code(grid):
    """Load here, once, what every forecast loads on first use: the compiled lookup and statistics
    kernels (from numba's cache) and the distance table, so that forked processes inherit them
    instead of each loading its own (about 0.5 s per process)."""
    import numpy as np

    prepared = grid.prepare([1e6, 1e6], [2.0, 2.0], [0.0, 0.0], [0.0, 0.0], warn=False)
    grid.locate([1e6], [2.0], [0.0], [0.0])
    grid.evaluate(prepared, [0], 1e4, 1.0, 1.0, 1.0, 1.0, 0.3, 0.0)
    grid.evaluate(prepared, [1, 0], 1e4, 1.0, 1.0, 1.0, 1.0, 0.3, 0.0)  # draws not grouped: a forecast's order
    stats.cumulative_bayes_factor_events(np.array([0, 1], dtype=np.int64), np.array([3.0]),
                                         np.array([1], dtype=np.uint64), 1, 2.0, np.empty(1))
    distance_from_redshift_table(np.array([1.0]))


# COMPILE_SECONDS (memforecast.runtime.resources): seconds the kernels of a forecast and a report take to compile on
# a 2-core 2.6 GHz machine (measured there: docs/performance.md §"The first run"); the first run's notice quotes it.


def compile_notice():
    """The one line a run prints when numba starts compiling its kernels (they were not in its cache).

    The CLI prints it through :func:`memforecast.grid.jit.on_first_compile`, so exactly when a
    compilation starts.
    """
    path, reason = numba_cache_location()
    if path is None and reason.startswith("not cached"):
        return (f"compiling the grid kernels for this machine: about {COMPILE_SECONDS} s (numba's cache has no writable "
                "directory, so every run compiles them; `memforecast compile` says where to put one)")
    where = "beside the package's modules" if path is None else f"in {path} ({reason})"
    return (f"compiling the grid kernels for this machine, once: about {COMPILE_SECONDS} s (later runs load them "
            f"from numba's cache {where}; `memforecast compile` does this ahead)")


def compile_kernels(grid):
    """Compile (or load from numba's cache) every kernel of forecasts and reports; build matplotlib's font list.

    What ``memforecast compile`` (and ``scripts/install.sh``) runs, so that the first forecast or
    report waits for no compiler.
    """
    _load_compiled_code(grid)
    grid.snr(1e6, 2.0, 0.0, 0.0, 1e4, 1.0, 1.0, 1.0, 1.0, 0.3, 0.0)
    import matplotlib.font_manager  # noqa: F401  (its first import writes the font list cache)


def _model_forecasts(model, grid, years, universes, seed, bf_noise, orderings, progress=None, threads=None,
                     gaps=None, chunk=None):
    """One model's forecasts for every duration and their stage timings: one job of :func:`run_forecasts`.

    ``threads`` (in a forked process) sets that process's lookup threads. The prepared Gram
    data is dropped from the returned populations (it is large and no later step reads it).
    """
    if threads is not None:
        from ..runtime.threads import set_threads

        set_threads(threads)
    timings = {}
    start = time.perf_counter()
    population = prepare_population(model, grid, chunk=chunk)
    timings["prepare"] = time.perf_counter() - start
    results = []
    for duration in years:
        if progress is not None:
            progress.set_description(f"{model.name} {duration} yr")
        results.append(forecast_model(population, grid, duration, universes, seed, bf_noise, orderings,
                                      progress=progress, timings=timings, gaps=gaps, chunk=chunk))
    light = replace(population, prepared=None)
    return [replace(r, population=light) for r in results], timings


def shared_file_warnings(models, years):
    """Warnings for durations whose universes must share 1-year files.

    A T-year universe draws T distinct files of a model's N; when N < 2T any two universes
    share at least 2T - N files (T^2 / N on average), so they are far from independent and the
    quantiles over universes understate the spread.

    Returns
    -------
    list of str
        One message per model and duration with fewer than 2T files.
    """
    messages = []
    for model in models:
        for t in years:
            n = model.n_files
            if n < 2 * t:
                messages.append(f"{model.name}: a {t}-year universe draws {t} of its {n} 1-year files, so any "
                                f"two universes share at least {2 * t - n} of them ({t * t / n:.1f} on "
                                f"average); give at least {2 * t} files for nearly independent universes")
    return messages


def available_memory_bytes():
    """Memory available to a new run [bytes] (Linux ``MemAvailable``), or None where unknown."""
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None
