#!/usr/bin/env python
"""Accuracy of a grid against direct compute_snr with the same settings.

Usage:  python scripts/validate_grid.py [--grid grids/default.parquet] [--n 500] [--seed 1]

Draws N random binaries (log-uniform M over the grid, q uniform in [1, 8],
chi uniform in [-0.8, 0.8], isotropic sky, cos(iota), phi_ref, psi uniform,
t_c uniform over 4 years, d_L = 1e4 Mpc) plus the paper's reference point,
computes SNR_tot and SNR_mem both directly and from the grid, and prints the
median and 95th percentile of the relative error (targets 1 % and 5 %),
separately for SNR_tot and SNR_mem over points where that SNR exceeds 1,
with the worst points.
"""

import argparse
import math
import time

import numpy as np

from memforecast.constants import YEAR_S
from memforecast.grid import load_grid
from memforecast.snr import compute_snr, prepare_signal


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default=None, help="grid file (default: the shipped grid)")
    parser.add_argument("--n", type=int, default=500)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    grid = load_grid(args.grid)
    waveform = grid.meta["waveform"]
    noise = grid.meta["noise"]
    lo, hi = grid.log10_mass[0], grid.log10_mass[-1]
    rng = np.random.default_rng(args.seed)
    n = args.n
    points = {
        "mass_msun": np.r_[1e6, 10 ** rng.uniform(lo, hi, n)],
        "q": np.r_[1.5, rng.uniform(1.0, 8.0, n)],
        "chi1z": np.r_[0.4, rng.uniform(-0.8, 0.8, n)],
        "chi2z": np.r_[0.4, rng.uniform(-0.8, 0.8, n)],
        "inclination": np.r_[math.pi / 3, np.arccos(rng.uniform(-1, 1, n))],
        "phase": np.r_[1.0, rng.uniform(0, 2 * math.pi, n)],
        "psi": np.r_[0.0, rng.uniform(0, math.pi, n)],
        "ra": np.r_[0.74, rng.uniform(0, 2 * math.pi, n)],
        "dec": np.r_[0.29, np.arcsin(rng.uniform(-1, 1, n))],
        "t_c": np.r_[0.0, rng.uniform(0, 4 * YEAR_S, n)],
    }
    distance = 1e4
    start = time.perf_counter()
    direct = np.empty((n + 1, 2))
    for i in range(n + 1):
        kw = {k: float(v[i]) for k, v in points.items()}
        r = compute_snr(distance_mpc=distance, model=waveform["model"], modes=waveform["modes"],
                        memory_terms=waveform["memory_terms"], galactic=noise["galactic"],
                        observation_years=noise["observation_years"], dt=waveform["dt_M"], **kw)
        direct[i] = r.snr_tot, r.snr_mem
        prepare_signal.cache_clear()
    t_direct = time.perf_counter() - start
    start = time.perf_counter()
    tot, mem = grid.snr(points["mass_msun"], points["q"], points["chi1z"], points["chi2z"], distance,
                        points["inclination"], points["phase"], points["psi"], points["ra"], points["dec"],
                        points["t_c"])
    t_grid = time.perf_counter() - start
    looked_up = np.stack([tot, mem], axis=1)
    print(f"grid {grid.path}\n     {grid.describe()}")
    print(f"{n} random points + the reference point; direct {t_direct:.1f} s, grid {t_grid * 1e3:.1f} ms")
    print(f"reference point: direct SNR_tot {direct[0, 0]:.5g} SNR_mem {direct[0, 1]:.5g} | "
          f"grid {looked_up[0, 0]:.5g} {looked_up[0, 1]:.5g}")
    for j, name in enumerate(("SNR_tot", "SNR_mem")):
        keep = direct[:, j] > 1.0
        err = np.abs(looked_up[keep, j] / direct[keep, j] - 1.0)
        print(f"{name}: {keep.sum()} points with {name} > 1: median |rel. error| {100 * np.median(err):.3f} % "
              f"(target 1 %), 95th percentile {100 * np.percentile(err, 95):.3f} % (target 5 %), "
              f"max {100 * err.max():.2f} %")
        worst = np.argsort(err)[::-1][:5]
        idx = np.nonzero(keep)[0][worst]
        for i, e in zip(idx, err[worst]):
            print(f"    worst: M={points['mass_msun'][i]:.3g} q={points['q'][i]:.2f} chi=({points['chi1z'][i]:+.2f},"
                  f"{points['chi2z'][i]:+.2f}) iota={points['inclination'][i]:.2f}: direct {direct[i, j]:.4g} "
                  f"grid {looked_up[i, j]:.4g} ({100 * e:.2f} %)")


if __name__ == "__main__":
    main()
