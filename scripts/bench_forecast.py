#!/usr/bin/env python
"""Time ``memforecast forecast --all`` for 4 and 10 years, 1000 universes each, stage by stage.

Usage:  python scripts/bench_forecast.py [--universes 1000] [--grid PATH] [--catalog DIR] [--repeats 3]

Runs the CLI in this process (after one warm-up run that loads the JIT caches), so the
printed figures are the forecast itself: reading the catalogues and the grid, the grid's
stage 1 per event, the extrinsic draws, the stage-2 lookups, the statistics (counts,
P(max), 500 orderings per universe) and writing tables and figures.  Target: under 60 s
in total on this machine for both durations of all eight models.
"""

import argparse
import contextlib
import io
import tempfile
import time

from memforecast import forecast as forecast_module
from memforecast.cli import main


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


def main_bench():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--universes", type=int, default=1000)
    parser.add_argument("--grid", default=None)
    parser.add_argument("--catalog", default=None)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run_once(args, f"{tmp}/warm")
        walls = []
        for i in range(args.repeats):
            wall, run = run_once(args, f"{tmp}/run{i}")
            walls.append(wall)
            draws = sum(int(r.per_universe["n_events"].sum()) for r in run.results)
            stages = ", ".join(f"{k} {v:.2f} s" for k, v in run.timings.items())
            print(f"run {i}: {wall:.1f} s total  ({stages})")
            print(f"        {draws:.3g} event draws over {len(run.results)} (model, duration) forecasts: "
                  f"{draws / run.timings['evaluate']:.3g} draws/s in the grid lookups, "
                  f"{draws / wall:.3g} draws/s end to end")
    best = min(walls)
    print(f"memforecast forecast --all --years 4 10 --universes {args.universes}: best {best:.1f} s, "
          f"median {sorted(walls)[len(walls) // 2]:.1f} s (target < 60 s: {'met' if best < 60 else 'MISSED'}; "
          f"{60 / best:.1f}x margin)")


if __name__ == "__main__":
    main_bench()
