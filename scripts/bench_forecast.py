#!/usr/bin/env python
"""Time ``memforecast forecast --all --years 4 10``, stage by stage, beside the previous lookup kernel.

Usage:  python scripts/bench_forecast.py [--universes 1000] [--grid PATH] [--catalog DIR] [--repeats 3]
                                         [--threads N] [--no-previous]

Runs the CLI in this process (after one warm-up run that loads the JIT caches), so the
printed figures are the forecast itself: reading the catalogues and the grid, the grid's
stage 1 per event, the extrinsic draws, the stage-2 lookups, the statistics (counts,
P(max), 500 orderings per universe) and writing tables and figures.  Then the same
forecast with the previous stage-2 kernel (memforecast.grid.reference: one draw at a
time, one thread) in place of SNRGrid.evaluate, and a check that both give the same
per-universe counts.  Target: under 6 s per run on this machine, >= 2.5x the previous.
The whole process (interpreter start, imports, cache loads) adds about 1-2 s: time it
with an external timer for that figure.  The models run in parallel processes (each with
its share of the lookup threads), so the stage times are summed over processes: process-
seconds, not wall time.
"""

import argparse
import contextlib
import io
import tempfile
import time

import numpy as np
import pyarrow.parquet as pq

from memforecast.population import forecast as forecast_module
from memforecast.cli import main
from memforecast.grid import SNRGrid, get_threads, reference, set_threads

COUNT_COLUMNS = ("n_events", "n_detected", "n_snr_mem_gt_3", "n_snr_mem_gt_5", "n_precision_25", "n_precision_10",
                 "n_precision_5", "n_bf_spread_held")


def run_once(args, out):
    captured = {}
    original = forecast_module.run_forecasts

    def recording(*a, **kw):
        run = original(*a, **kw)
        captured["run"] = run
        return run

    forecast_module.run_forecasts = recording
    argv = ["forecast", "--all", "--years", "4", "10", "--universes", str(args.universes), "--out", out,
            "--no-progress"]
    if args.grid:
        argv += ["--grid", args.grid]
    if args.catalog:
        argv += ["--catalog", args.catalog]
    if args.threads:
        argv += ["--threads", str(args.threads)]
    buffer = io.StringIO()
    start = time.perf_counter()
    try:
        with contextlib.redirect_stdout(buffer):
            status = main(argv)
    finally:
        forecast_module.run_forecasts = original
    wall = time.perf_counter() - start
    if status != 0:
        raise SystemExit(f"memforecast forecast exited with {status}")
    return wall, captured["run"]


@contextlib.contextmanager
def previous_kernel():
    """SNRGrid.evaluate through the previous kernel (columns unpacked once per prepared model)."""
    original = SNRGrid.evaluate
    columns = {}

    def evaluate(self, prepared, event, distance_mpc, inclination, phase, psi, ecliptic_longitude, ecliptic_latitude,
                 t_c=0.0):
        args = (distance_mpc, inclination, phase, psi, ecliptic_longitude, ecliptic_latitude, t_c)
        key = id(prepared)
        if key not in columns:
            columns.clear()
            columns[key] = (prepared, [reference.column_layout(prepared.gram_ae, self.layouts["AE"].size),
                                       reference.column_layout(prepared.gram_t, self.layouts["T"].size)])
        arrays = [np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), np.shape(event)))
                  for a in args]
        event = np.ascontiguousarray(event, dtype=np.int64)
        tot, mem = np.empty(event.size), np.empty(event.size)
        reference.evaluate_draws(self.extrinsic_tables, *columns[key][1], event, *arrays, tot, mem)
        return tot, mem

    SNRGrid.evaluate = evaluate
    try:
        yield
    finally:
        SNRGrid.evaluate = original


def report(label, wall, run):
    draws = sum(int(r.per_universe["n_events"].sum()) for r in run.results)
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in run.timings.items())
    print(f"{label}: {wall:.1f} s total  ({stages})")
    print(f"        {draws:.3g} event draws over {len(run.results)} (model, duration) forecasts: "
          f"{draws / run.timings['evaluate']:.3g} draws/s in the grid lookups, {draws / wall:.3g} draws/s end to end")


def main_bench():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--universes", type=int, default=1000)
    parser.add_argument("--grid", default=None)
    parser.add_argument("--catalog", default=None)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=None, help="lookup threads (default: all cores)")
    parser.add_argument("--no-previous", action="store_true", help="skip the run with the previous kernel")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run_once(args, f"{tmp}/warm")
        walls = []
        for i in range(args.repeats):
            wall, run = run_once(args, f"{tmp}/run{i}")
            walls.append(wall)
            report(f"run {i} ({get_threads()} lookup threads)", wall, run)
        best = min(walls)
        print(f"memforecast forecast --all --years 4 10 --universes {args.universes}: best {best:.1f} s, "
              f"median {sorted(walls)[len(walls) // 2]:.1f} s (target < 6 s: {'met' if best < 6 else 'MISSED'})")
        if args.no_previous:
            return
        with previous_kernel():
            set_threads(1)
            wall_previous, run_previous = run_once(args, f"{tmp}/previous")
            set_threads(None)
        report("previous kernel (1 thread)", wall_previous, run_previous)
        new = pq.read_table(f"{tmp}/run0/universes.parquet").to_pandas()
        old = pq.read_table(f"{tmp}/previous/universes.parquet").to_pandas()
        same = all(np.array_equal(new[c].to_numpy(), old[c].to_numpy()) for c in COUNT_COLUMNS)
        snr = np.nanmax(np.abs(new["max_snr_mem"].to_numpy() / old["max_snr_mem"].to_numpy() - 1))
        print(f"speed-up over the previous kernel: {wall_previous / best:.2f}x in-process (target 2.5x); lookups "
              f"{run_previous.timings['evaluate'] / run.timings['evaluate']:.2f}x")
        print(f"per-universe counts {'identical' if same else 'DIFFER'}; largest relative difference of max SNR_mem "
              f"{snr:.2g}; forecast.csv {'identical' if open(f'{tmp}/run0/forecast.csv').read() == open(f'{tmp}/previous/forecast.csv').read() else 'DIFFERS'}")


if __name__ == "__main__":
    main_bench()
