#!/usr/bin/env python
"""Peak memory and time of reading one catalogue file, per format, beside the previous code in the same run.

Usage:  python scripts/bench_read.py FILE [FILE ...] [--previous SRC] [--repeats 3]

Each read runs in a child process (``python -c``), which imports memforecast, notes its resident set, reads
the file twice, timed: the format's reader alone (``CatalogueFormat.read``: the raw columns) and
:func:`memforecast.population.catalogs.read_catalogue` (the reader, the unit checks and validation: the
``Catalogue`` a forecast keeps), and prints the growth of its peak resident set over the start
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) in bytes per row, with the wall and CPU seconds.  With
``--previous SRC`` (the ``src`` directory of an earlier checkout, e.g. a ``git worktree`` of main) every read
is paired with the same read on that code, in turn (A B A B ...), and the medians printed side by side.

Make the files of one catalogue year in every format with, e.g.::

    python scripts/make_large_catalogue.py --out /tmp/year-2m --files 1 --events 2000000
    python -c "import pyarrow.parquet as pq, pyarrow.csv as pc; pc.write_csv(pq.read_table('/tmp/year-2m/year_000.parquet'), '/tmp/year_000.csv')"
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
from memforecast.population.catalogs import read_catalogue
from memforecast.population.catalogs.registry import format_for

def rss():
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * resource.getpagesize()

path, what = sys.argv[1], sys.argv[2]
start_rss = rss()
wall, cpu = time.perf_counter(), time.process_time()
if what == "reader":
    raw, _, _ = format_for(path).read(path, None)
    rows = len(raw["z"])
else:
    rows = read_catalogue(path).n_read
wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"rows": rows, "wall": wall, "cpu": cpu, "peak_growth": max(0, peak - start_rss)}))
"""


def read_once(src, path, what):
    env = dict(os.environ, PYTHONPATH=src)
    done = subprocess.run([sys.executable, "-c", CHILD, path, what], env=env, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"reading {path} failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+")
    parser.add_argument("--previous", default=None, help="src directory of the previous code, run in turn")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    codes = [("this", here)] + ([("previous", args.previous)] if args.previous else [])
    print(f"{'file':>28} {'what':>10} {'code':>8} {'rows':>9} {'wall s':>7} {'CPU s':>7} {'peak MB':>8} {'B/row':>7}")
    for path in args.files:
        for what in ("reader", "catalogue"):
            runs = {label: [] for label, _ in codes}
            for _ in range(args.repeats):
                for label, src in codes:
                    runs[label].append(read_once(src, path, what))
            for label, results in runs.items():
                rows = results[0]["rows"]
                wall, cpu, peak = (statistics.median(r[key] for r in results) for key in ("wall", "cpu", "peak_growth"))
                print(f"{os.path.basename(path):>28} {what:>10} {label:>8} {rows:9d} {wall:7.2f} {cpu:7.2f} "
                      f"{peak / 1e6:8.0f} {peak / max(rows, 1):7.0f}")


if __name__ == "__main__":
    main()
