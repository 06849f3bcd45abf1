#!/usr/bin/env python
"""Peak memory and time of whole ``memforecast forecast`` processes beside ``mf.estimate_forecast``.

Usage:  python scripts/bench_memory.py [--universes 1000 5000 20000] [--years 4] [--catalog DIR]
                                       [--previous PATH] [--repeats 1]

For each ``--universes`` it runs ``python -m memforecast forecast`` as a child process (the
interpreter, imports, the grid's read and the forked model processes all counted), reads the
operating system's accounting of the finished run (``resource.getrusage(RUSAGE_CHILDREN)``: the
largest single process's peak resident memory, user and system CPU seconds) and the wall time, and
prints them beside the estimate (``memory_bytes``, ``seconds``) and their ratios. With
``--previous PATH`` (the ``src`` directory of an earlier checkout, e.g. a ``git worktree`` of main)
each run is paired with the same command on that code, in turn (A B A B ...), and the ratios
printed. The 2-million-event catalogue year of issue 34::

    python scripts/make_large_catalogue.py --out /tmp/year-2m --files 1 --events 2000000
    python scripts/bench_memory.py --catalog /tmp/year-2m --universes 20 --years 1

On a shared machine, quote the CPU seconds beside the wall time: the estimate's time is for cores
this run has to itself.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time


def run(src, args, universes, out):
    """One whole forecast process: (wall s, CPU s, peak RSS bytes of the largest process)."""
    env = dict(os.environ, PYTHONPATH=src)
    command = [sys.executable, "-c",
               "import resource, sys\nfrom memforecast.cli import main\nstatus = main(sys.argv[1:])\n"
               "peak = max(resource.getrusage(w).ru_maxrss for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))\n"
               "print('PEAK', peak * 1024, file=sys.stderr)\nsys.exit(status)",
               "forecast", "--universes", str(universes), "--years", *map(str, args.years), "--out", out,
               "--no-progress"]
    if args.catalog:
        command += ["--catalog", args.catalog]
    else:
        command += ["--all"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"forecast failed ({done.returncode}):\n{done.stderr[-2000:]}")
    peak = int(next(line.split()[1] for line in done.stderr.splitlines() if line.startswith("PEAK")))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    stages = next((line for line in done.stdout.splitlines() if line.startswith("time per stage")), "")
    return wall, cpu, peak, stages


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--universes", type=int, nargs="+", default=[1000, 5000, 20000])
    parser.add_argument("--years", type=int, nargs="+", default=[4])
    parser.add_argument("--catalog", default=None)
    parser.add_argument("--previous", default=None, help="src directory of the previous code, run in turn")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args(argv)
    import memforecast as mf

    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    print(f"{'universes':>9} {'code':>8} {'wall s':>8} {'CPU s':>8} {'peak MB':>8} {'est MB':>7} {'mem ratio':>9} "
          f"{'est s':>7} {'(CPU/cores) ratio':>17}")
    for universes in args.universes:
        cost = mf.estimate_forecast(years=args.years, universes=universes, catalog=args.catalog)
        for _ in range(args.repeats):
            for label, src in [("this", here)] + ([("previous", args.previous)] if args.previous else []):
                with tempfile.TemporaryDirectory(prefix="bench_memory_") as work:
                    wall, cpu, peak, stages = run(src, args, universes, os.path.join(work, "out"))
                share = cpu / max(1, cost["threads"])
                print(f"{universes:9d} {label:>8} {wall:8.1f} {cpu:8.1f} {peak / 1e6:8.0f} "
                      f"{cost['memory_bytes'] / 1e6:7.0f} {cost['memory_bytes'] / peak:9.2f} {cost['seconds']:7.1f} "
                      f"{cost['seconds'] / share:17.2f}   {stages}", flush=True)


if __name__ == "__main__":
    main()
