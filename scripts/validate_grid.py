#!/usr/bin/env python
"""Accuracy of a grid against direct compute_snr with the same settings: ``memforecast grids validate``.

Usage:  python scripts/validate_grid.py [NAME|PATH] [--points 500] [--seed 0] [--workers N] [--no-store]

A thin wrapper kept for old habits: the sample (the grid's whole range), the statistics and the
record stored in the grid file are those of :func:`memforecast.grid.accuracy.measure_accuracy`
(docs/grid.md §10); by default the shipped grid, and the result is stored in its metadata
(``--no-store`` only prints it).
"""

import sys

from memforecast.cli import main

if __name__ == "__main__":
    argv = sys.argv[1:]
    if not argv or argv[0].startswith("-"):
        argv = ["default"] + argv
    sys.exit(main(["grids", "validate", *argv]))
