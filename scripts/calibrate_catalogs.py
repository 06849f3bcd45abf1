#!/usr/bin/env python
"""Calibrate the synthetic presets' merger rates on the paper's detected-event column.

Usage:  python scripts/calibrate_catalogs.py [--grid PATH] [--iterations 4] [--universes 1000]

Only ``rate_per_year`` is calibrated (memforecast.catalogs.synthetic).  For each preset with a
non-zero target, the rate is rescaled by target / median(detected in 4 yr) and the files are
redrawn, until the median lies within 3 % of the target (or 1 event) (at most --iterations times); presets
whose target is 0 keep their rate and are only checked (median <= 4).  The files are drawn in a
temporary directory with the shipped seed, exactly as ``memforecast synth-catalogs`` draws them,
and the forecast is the real one (default grid, 4 years, 1000 universes, seed 0).

It prints the rates to paste into PRESETS and the calibration table of catalogs/README.md.
After pasting, regenerate the shipped files:  memforecast synth-catalogs --out catalogs
"""

import argparse
import dataclasses
import tempfile

from memforecast.catalogs import read_model
from memforecast.catalogs.synthetic import DEFAULT_SEED, DEFAULT_YEARS, PRESETS, write_preset
from memforecast.forecast import forecast_model
from memforecast.grid import load_grid
from memforecast.universes import prepare_population


def detected_median(preset, grid, universes, tmp):
    write_preset(preset, tmp, DEFAULT_YEARS, DEFAULT_SEED)
    population = prepare_population(read_model(f"{tmp}/{preset.name}"), grid)
    result = forecast_model(population, grid, 4, universes, seed=0)
    return result.summary["n_detected_median"], result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default=None)
    parser.add_argument("--iterations", type=int, default=4)
    parser.add_argument("--universes", type=int, default=1000)
    args = parser.parse_args()
    grid = load_grid(args.grid)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for preset in PRESETS.values():
            median, result = detected_median(preset, grid, args.universes, tmp)
            target = preset.target_detected_4yr
            for _ in range(args.iterations if target > 0 else 0):
                if abs(median - target) <= max(0.03 * target, 1.0):
                    break
                preset = dataclasses.replace(preset, rate_per_year=round(preset.rate_per_year * target / median, 3))
                median, result = detected_median(preset, grid, args.universes, tmp)
            s = result.summary
            rows.append((preset, median, s["n_detected_lo"], s["n_detected_hi"], result.population))
            print(f"{preset.name:18s} rate {preset.rate_per_year:9.3f}/yr  median detected {median:7.1f} "
                  f"(target {target})", flush=True)
    print("\nrates for PRESETS:")
    for preset, *_ in rows:
        print(f"    {preset.name!r}: {preset.rate_per_year!r},")
    print("\n| model | rate [1/yr] | target (paper, 4 yr) | median detected (4 yr) | 2.5-97.5 % | difference "
          "| dropped |")
    print("|---|---|---|---|---|---|---|")
    for preset, median, lo, hi, population in rows:
        target = preset.target_detected_4yr
        diff = f"{100 * (median - target) / target:+.1f} %" if target >= 40 else f"{median - target:+.1f}"
        print(f"| {preset.name} | {preset.rate_per_year:g} | {target} | {median:g} | {lo:g}-{hi:g} | {diff} "
              f"| {100 * population.dropped_fraction:.1f} % |")


if __name__ == "__main__":
    main()
