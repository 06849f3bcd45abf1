"""SNR_mem / SNR_osc over mass: where orphan memories (SNR_mem > 3 with SNR_osc < 8) can exist at all.

The ratio does not depend on the distance (both SNRs scale as 1/d_L), so an orphan is possible only where
SNR_mem / SNR_osc > 3 / 8 = 0.375 for some orientation. Two parts:

* the grid's lookups (``SNRGrid.snr``, ``SNRGrid.snr_osc``) at masses across its axis, ``--grid-draws``
  random orientations each (isotropic sky and inclination, uniform phase, psi and t_c over 4 years), for
  q 2, chi 0.5 / 0.5 and for q, spins uniform over [1, 10] and [-0.9, 0.9];
* the direct computation (``memforecast.compute_snr`` with the grid's settings,
  ``memforecast.grid.accuracy.direct_options``) below and around the grid's lowest mass (1e3-3e4 Msun),
  ``--direct-draws`` orientations each (q 2, chi 0.5 / 0.5), on ``--workers`` processes.

It prints per mass the median, 95th percentile and maximum of the ratio, and the fraction of orientations
above 0.375. A segment of 10 cycles (the grid's) gives a lower bound of the whole inspiral's SNR_osc, so
the ratio, and an orphan count made with it, are upper bounds.

    python scripts/scan_memory_ratio.py [--grid-draws 20000] [--direct-draws 24] [--workers 2]
"""

from __future__ import annotations

import argparse
import math
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import memforecast as mf
from memforecast.grid.accuracy import direct_options

YEAR_S = 365.25 * 86400.0
#: SNR_mem / SNR_osc above which an orphan (SNR_mem > 3 with SNR_osc < 8) is possible.
ORPHAN_RATIO = 3.0 / 8.0


def orientations(rng, n):
    return dict(inclination=np.arccos(rng.uniform(-1, 1, n)), phase=rng.uniform(0, 2 * math.pi, n),
                psi=rng.uniform(0, math.pi, n), ra=rng.uniform(0, 2 * math.pi, n),
                dec=np.arcsin(rng.uniform(-1, 1, n)), t_c=rng.uniform(0, 4 * YEAR_S, n))


def line(label, ratio):
    ratio = np.asarray(ratio)
    return (f"{label:>28}  {np.median(ratio):9.4f}  {np.percentile(ratio, 95):9.4f}  {ratio.max():9.4f}  "
            f"{np.mean(ratio > ORPHAN_RATIO):8.3f}")


def direct_snrs(job):
    options, mass, angles = job
    r = mf.compute_snr(mass, 2.0, 0.5, 0.5, 1e4, **angles, **options)
    return r.snr_tot, r.snr_mem, r.snr_osc


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid-draws", type=int, default=20000)
    parser.add_argument("--direct-draws", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=20261225)
    args = parser.parse_args()
    grid = mf.load_grid()
    rng = np.random.default_rng(args.seed)
    lo, hi = np.log10(grid.mass_range_msun)
    header = f"{'':>28}  {'median':>9}  {'p95':>9}  {'max':>9}  {'> 0.375':>8}"
    print(f"SNR_mem / SNR_osc from the grid ({grid.describe()})")
    print(header)
    n = args.grid_draws
    for log_m in np.arange(lo, hi + 1e-9, 0.5):
        mass = 10 ** log_m
        for label, q, c1, c2 in (("q 2, chi 0.5/0.5", 2.0, 0.5, 0.5),
                                 ("q, chi random", rng.uniform(1, 10, n), rng.uniform(-0.9, 0.9, n),
                                  rng.uniform(-0.9, 0.9, n))):
            angles = orientations(rng, n)
            tot, mem = grid.snr(mass, q, c1, c2, 1e4, **angles)
            osc = grid.snr_osc(mass, q, c1, c2, 1e4, **angles)
            print(line(f"M 10^{log_m:.2f}, {label}", mem / osc))
    options = direct_options(grid.meta)
    masses = 10 ** np.array([3.0, 3.25, 3.5, 3.75, 4.0, 4.25, 4.5])
    jobs, drawn = [], []
    for mass in masses:
        angles = orientations(rng, args.direct_draws)
        drawn.append(angles)
        jobs += [(options, float(mass), {k: float(v[i]) for k, v in angles.items()}) for i in range(args.direct_draws)]
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        snrs = np.array(list(pool.map(direct_snrs, jobs, chunksize=4))).reshape(masses.size, args.direct_draws, 3)
    print(f"\nSNR_mem / SNR_osc computed directly (compute_snr, the grid's settings; q 2, chi 0.5/0.5; "
          f"{time.perf_counter() - start:.0f} s on {args.workers} processes)")
    print(header + "   grid SNR_osc / direct - 1, inside the grid: median, max")
    for mass, direct, angles in zip(masses, snrs, drawn):
        text = line(f"M 10^{math.log10(mass):.2f}, direct", direct[:, 1] / direct[:, 2])
        if grid.mass_range_msun[0] <= mass <= grid.mass_range_msun[1]:
            error = np.abs(grid.snr_osc(mass, 2.0, 0.5, 0.5, 1e4, **angles) / direct[:, 2] - 1.0)
            text += f"   {np.median(error):.2e}  {error.max():.2e}"
        print(text)


if __name__ == "__main__":
    main()
