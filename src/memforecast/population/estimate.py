"""What a forecast will cost, before any work: its event draws, peak memory and wall time.

:func:`forecast_cost` is the one estimate of a forecast's size (``mf.estimate_forecast``, the
printed estimate of ``memforecast forecast`` and ``report``, and their refusal of runs that do not
fit).  It counts what the run will hold and do from the models' events and the grid, and prices them
with two tables:

* :data:`KERNEL_RATES`: the grid's lookup kernels per core (stage 1 per event, stage 2 per draw).
  The one place those rates live: a faster kernel updates them here and every estimate follows.
* :data:`COSTS`: the rest of a forecast (start-up, reading, the extrinsic draws, the statistics, the
  writing) and the bytes per event, draw and universe of the arrays a forecast allocates
  (:mod:`memforecast.population.universes`, :mod:`memforecast.population.stats`); tests/test_estimate.py
  checks those bytes against the arrays actually allocated.

Memory is the peak resident set of the largest process (what ``/usr/bin/time -v`` reports as
"Maximum resident set size"): the start-up and the grid, every model's events as kept after the read,
and the larger of the read's transient (the files read at once: their columns as read and their
validation, :data:`COSTS` ``read_transient_bytes_per_row``) and the forecast's: the largest model's
working set (its events on the grid, its prepared Gram data, one chunk of draws, the detected draws of a
group of batches), plus every forecast's per-universe values and their tables.

Before any event is read, the same estimate runs on the files' sizes (:func:`catalogue_cost`, from
:func:`memforecast.population.catalogs.sizes.catalogue_sizes`), every event counted as on the grid: an
upper bound, what a run is refused with before its catalogue is read.
Time is wall time on :func:`memforecast.runtime.threads.get_threads` cores: the fixed part, the
reading, and the models' compute shared by the processes that run them.
"""

from __future__ import annotations

import os

import numpy as np

from . import stats, universes as uni
from ..runtime import threads

#: Rates of the grid's lookup kernels on one core of the development machine (AMD EPYC, AVX2, 2 cores,
#: shared): stage 1 (:meth:`memforecast.grid.SNRGrid.prepare`) in events per second and stage 2
#: (:meth:`memforecast.grid.SNRGrid.evaluate`, draws grouped by event) in draws per second, as a
#: forecast runs them (``memforecast forecast``'s "time per stage" over its events and draws).  Stage 1's
#: rate is the cell-ordered kernel's on an idle machine: 1.7 million in-grid events of a 2-million-event
#: year prepared in 22.7 s on 2 threads (3.7e4 per core; 1.5e4 before the cell order).
KERNEL_RATES = {"prepare_events_per_second": 3.7e4, "evaluate_draws_per_second": 1.0e6}

#: The other costs of a forecast, measured as :data:`KERNEL_RATES` (docs/performance.md, "The estimate").
#: Seconds: ``start_seconds`` (interpreter, imports, the grid's read, the figures' set-up), per catalogue
#: event read, per draw of the extrinsic parameters and of the statistics (one core), per written
#: universe row, and per model and duration written (tables and two figures).  Bytes: ``base_bytes`` (the
#: process with the grid loaded), per event read (the catalogue's columns and their validated copies),
#: per event on the grid (a model's detector-frame arrays), per draw of a chunk being evaluated and
#: counted, per universe of each model and duration (its values, its tables), and the share of draws
#: detected (held until their batch's Bayes factor, :data:`memforecast.population.stats.DETECTED_BYTES`
#: each; at most all of them, the bound used).  ``write_seconds_per_forecast`` and ``bytes_per_universe``
#: were refitted on an idle AMD EPYC (AVX2, 2 cores) after the cell-ordered stage 1, from whole-process
#: runs of ``forecast --years 4 10`` at 1k, 5k and 20k universes (docs/performance.md, "The estimate").
COSTS = {"start_seconds": 5.0, "read_seconds_per_event": 1.5e-6, "read_text_seconds_per_event": 7.5e-6,
         "draws_seconds_per_draw": 3.0e-7,
         "stats_seconds_per_draw": 3.0e-7, "write_seconds_per_universe": 1.0e-5,
         "write_seconds_per_forecast": 0.25,
         "base_bytes": 264e6, "read_bytes_per_event": 40.0, "read_transient_bytes_per_row": 130.0,
         "population_bytes_per_event": 120.0,
         "chunk_bytes_per_draw": 170.0, "bytes_per_universe": 300.0, "detected_share": 1.0,
         "detected_transient": 1.2}


def model_events(model, grid):
    """A model's events on ``grid`` per 1-year file (:func:`memforecast.population.universes.detector_frame`
    and the grid's range cut, as :func:`~memforecast.population.universes.prepare_population` makes them).

    Returns
    -------
    ndarray of int
        In-grid events of each file.
    """
    mass, q, chi1, chi2, _, file_index = uni.detector_frame(model)
    inside = grid.locate(mass, q, chi1, chi2) == 0
    return np.bincount(file_index[inside], minlength=model.n_files).astype(np.int64)


def forecast_cost(models, grid, years, universes, n_grids=1, in_grid=None, chunk=None):
    """Estimate, before any work, a forecast's event draws, peak memory [bytes] and wall time [s].

    Parameters
    ----------
    models : sequence of memforecast.population.catalogs.PopulationModel
    grid : memforecast.grid.SNRGrid
    years : sequence of int
        The durations.
    universes : int
        Universes per model and duration.
    n_grids : int
        Grids the same universes run on (a systematics table: every grid's forecasts).
    in_grid : list of ndarray, optional
        :func:`model_events` of each model (computed when not given).
    chunk : int, optional
        Events prepared and evaluated at once (``run_forecasts(chunk=)``; default
        :data:`memforecast.population.universes.PREPARE_CHUNK`).

    Returns
    -------
    dict
        ``draws`` (event draws of every model, duration and grid), ``events`` (events read),
        ``events_in_grid``, ``memory_bytes``, ``seconds``, ``stage_seconds`` (``start``, ``read``,
        ``prepare``, ``evaluate``, ``draws``, ``stats``, ``write``: wall seconds of each),
        ``memory_parts`` (bytes of ``base``, ``catalogue`` (the events kept), ``read`` (the read's transient
        beyond them) and ``model`` and ``universes`` (the forecast's), of which the larger of ``read`` and
        ``model + universes`` counts), ``processes``, ``threads``.
    """
    years = [int(y) for y in years]
    in_grid = [model_events(m, grid) for m in models] if in_grid is None else in_grid
    rates, c = KERNEL_RATES, COSTS
    pb = uni.prepared_bytes_per_event(grid)
    cores = max(1, threads.get_threads())
    processes = max(1, min(cores, len(models))) if len(models) > 1 else 1
    share = max(1, cores // processes)  # lookup threads of each model's process
    events = sum(m.n_read for m in models)
    per_model, working = [], []
    total_draws = 0.0
    for model, per_file in zip(models, in_grid):
        n_in = int(per_file.sum())
        mean_file = n_in / max(model.n_files, 1)
        draws = [universes * y * mean_file for y in years]
        total_draws += n_grids * sum(draws)
        threaded = n_grids * (n_in / rates["prepare_events_per_second"]
                              + sum(draws) / rates["evaluate_draws_per_second"])
        serial = n_grids * sum(draws) * (c["draws_seconds_per_draw"] + c["stats_seconds_per_draw"])
        per_model.append((threaded, serial))
        working.append(_model_bytes(per_file, n_in, pb, draws, universes, model.n_files, years, chunk))
    # the models' processes: the largest first, each with its share of the lookup threads
    compute = [t / share + s for t, s in per_model]
    wall_compute = max(sum(compute) / processes, max(compute, default=0.0))
    split = {"prepare": 1.0 / rates["prepare_events_per_second"], "evaluate": 1.0 / rates["evaluate_draws_per_second"]}
    n_events_in = sum(int(p.sum()) for p in in_grid)
    parts_core = {"prepare": n_grids * n_events_in * split["prepare"] / share,
                  "evaluate": total_draws * split["evaluate"] / share,
                  "draws": total_draws * c["draws_seconds_per_draw"],
                  "stats": total_draws * c["stats_seconds_per_draw"]}
    scale = wall_compute / max(sum(parts_core.values()), 1e-30)
    forecasts = len(models) * len(years) * n_grids
    stage_seconds = {"start": c["start_seconds"], "read": sum(_read_seconds(m) for m in models),
                     **{k: v * scale for k, v in parts_core.items()},
                     "write": forecasts * (c["write_seconds_per_forecast"] + universes * c["write_seconds_per_universe"])}
    memory_parts = {"base": c["base_bytes"] + grid_bytes(grid), "catalogue": events * c["read_bytes_per_event"],
                    "read": max((_read_bytes(m) for m in models), default=0.0),
                    "model": max(working, default=0.0),
                    "universes": forecasts * universes * c["bytes_per_universe"]}
    parts = memory_parts
    memory = parts["base"] + parts["catalogue"] + max(parts["read"], parts["model"] + parts["universes"])
    return {"draws": float(total_draws), "events": int(events), "events_in_grid": int(n_events_in),
            "memory_bytes": float(memory), "seconds": float(sum(stage_seconds.values())),
            "stage_seconds": stage_seconds, "memory_parts": memory_parts, "processes": processes, "threads": cores}


def catalogue_cost(sizes, grid, years, universes, n_grids=1, chunk=None):
    """:func:`forecast_cost` before any event is read: from each model's rows per file
    (:class:`memforecast.population.catalogs.sizes.CatalogueSize`), every row counted as an event on the grid
    (an upper bound of the draws, the memory and the time).

    Returns
    -------
    dict
        As :func:`forecast_cost`, with ``"source": "sizes"`` (``forecast_cost`` of read models says ``"events"``).
    """
    cost = forecast_cost(sizes, grid, years, universes, n_grids, in_grid=[size.rows for size in sizes], chunk=chunk)
    return {**cost, "source": "sizes"}


def _read_seconds(model):
    """Seconds to read a model's files (text at its own rate; one core)."""
    c = COSTS
    files = getattr(model, "years", None)
    paths = [cat.path for cat in files] if files is not None else list(getattr(model, "paths", []))
    rows = [cat.n_read for cat in files] if files is not None else [int(n) for n in model.rows]
    if len(paths) != len(rows):
        paths = [""] * len(rows)
    return sum(n * (c["read_text_seconds_per_event"] if _is_text(path) else c["read_seconds_per_event"])
               for n, path in zip(rows, paths))


def _is_text(path):
    from .catalogs.registry import catalogue_format

    return bool(path) and catalogue_format(os.path.basename(path)) == "text"


def _read_bytes(model):
    """The read's transient memory beyond the kept events [bytes]: the largest files read at once
    (:data:`memforecast.population.catalogs.model.READ_THREADS`), their columns and validation."""
    from .catalogs.model import READ_THREADS

    files = getattr(model, "years", None)
    rows = sorted(([cat.n_read for cat in files] if files is not None else [int(n) for n in model.rows]), reverse=True)
    return sum(rows[:READ_THREADS]) * COSTS["read_transient_bytes_per_row"]


def grid_bytes(grid):
    """Bytes of the grid's tables in memory."""
    return int(sum(a.nbytes for a in vars(grid).values() if isinstance(a, np.ndarray)))


def _model_bytes(per_file, n_in, pb, draws, universes, n_files, years, chunk=None):
    """A model's working set at its peak [bytes]: its events on the grid, prepared whole or a chunk at a time,
    one chunk of draws, and the detected draws of the largest group of batches (module docstring)."""
    c = COSTS
    step = chunk or uni.PREPARE_CHUNK
    whole = n_in * pb <= uni.PREPARED_BUDGET and (chunk is None or n_in <= chunk)
    largest = int(per_file.max(initial=0))
    prepared = n_in * pb if whole else min(step, largest) * pb
    users = [universes * y / max(n_files, 1) for y in years]  # universes that use one file
    chunk = max((min(uni.CHUNK_DRAWS, min(step, largest) * u) for u in users), default=0)
    batch = max((d / -(-universes // uni.UNIVERSE_BATCH) for d in draws), default=0.0)  # draws of one batch
    group = max(batch, min(uni.DRAW_BUDGET, max(draws, default=0.0)))
    detected = group * c["detected_share"] * stats.DETECTED_BYTES * c["detected_transient"]
    return n_in * c["population_bytes_per_event"] + prepared + chunk * c["chunk_bytes_per_draw"] + detected
