#!/usr/bin/env python
"""Throughput of grid lookups against direct computation, measured in one run.

Usage:  python scripts/bench_lookup.py [--grid PATH] [--draws 2000000] [--events 200000]

After JIT warm-up, on one core (the kernels are single-threaded):
  * two-stage path: 1000 events prepared once, then random extrinsic draws
    (target >= 1e6 draws/s), in random order and grouped by event;
  * random events through SNRGrid.snr (ICRS sky, target >= 1e5 events/s),
    and the same with an ecliptic sky (no conversion);
  * direct compute_snr (SEOBNRv5HM, new waveform each time) for the ratios.
It also prints the flops and bytes each draw needs, to say what bounds it.
"""

import argparse
import math
import time

import numpy as np

from memforecast.constants import YEAR_S
from memforecast.grid import load_grid


def random_extrinsic(rng, n):
    return dict(distance_mpc=10 ** rng.uniform(3, 5, n), inclination=np.arccos(rng.uniform(-1, 1, n)),
                phase=rng.uniform(0, 2 * math.pi, n), psi=rng.uniform(0, math.pi, n),
                ecliptic_longitude=rng.uniform(0, 2 * math.pi, n),
                ecliptic_latitude=np.arcsin(rng.uniform(-1, 1, n)), t_c=rng.uniform(0, 4 * YEAR_S, n))


def random_intrinsic(rng, grid, n):
    lo, hi = grid.log10_mass[0], grid.log10_mass[-1]
    return (10 ** rng.uniform(lo, hi, n), rng.uniform(1, 8, n), rng.uniform(-0.8, 0.8, n), rng.uniform(-0.8, 0.8, n))


def best_of(func, repeats=3):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default=None)
    parser.add_argument("--draws", type=int, default=2_000_000)
    parser.add_argument("--events", type=int, default=200_000)
    parser.add_argument("--direct", type=int, default=10, help="direct compute_snr calls for the ratio")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    grid = load_grid(args.grid)
    # warm-up (JIT compilation or cache load)
    warm = grid.prepare(*random_intrinsic(rng, grid, 10))
    grid.evaluate(warm, np.arange(10), **random_extrinsic(rng, 10))

    prepared = grid.prepare(*random_intrinsic(rng, grid, 1000))
    event = rng.integers(0, 1000, args.draws)
    extrinsic = random_extrinsic(rng, args.draws)
    t_draws = best_of(lambda: grid.evaluate(prepared, event, **extrinsic))
    draws_per_s = args.draws / t_draws
    # event-major order, as a forecast can loop (each event's Gram data stays in L1/L2)
    order = np.argsort(event, kind="stable")
    sorted_event = event[order]
    t_sorted = best_of(lambda: grid.evaluate(prepared, sorted_event, **extrinsic))

    intrinsic = random_intrinsic(rng, grid, args.events)
    ext = random_extrinsic(rng, args.events)
    ra, dec = rng.uniform(0, 2 * math.pi, args.events), np.arcsin(rng.uniform(-1, 1, args.events))

    def one_shot_ecliptic():
        p = grid.prepare(*intrinsic)
        grid.evaluate(p, np.arange(args.events), **ext)

    t_events_ecl = best_of(one_shot_ecliptic)
    t_prepare = best_of(lambda: grid.prepare(*intrinsic))
    t_events = best_of(lambda: grid.snr(*intrinsic, ext["distance_mpc"], ext["inclination"], ext["phase"],
                                        ext["psi"], ra, dec, ext["t_c"]), repeats=2)

    from memforecast.snr import compute_snr, prepare_signal

    compute_snr(1e6, 1.5, 0.4, 0.4, 1e4, 1.0, 1.0, 0.0, ra=0.74, dec=0.29)
    start = time.perf_counter()
    for i in range(args.direct):
        prepare_signal.cache_clear()
        compute_snr(float(intrinsic[0][i]), float(intrinsic[1][i]), float(intrinsic[2][i]), float(intrinsic[3][i]),
                    1e4, 1.0, 1.0, 0.0, ra=0.74, dec=0.29)
    direct_per_s = args.direct / (time.perf_counter() - start)

    dim_ae = grid.layouts["AE"].size
    dim_t = grid.layouts["T"].size
    pad_ae, pad_t = prepared.gram_ae.shape[2] // 2, prepared.gram_t.shape[2] // 2
    # (Q x)_i over padded columns: 8 flops per complex MAC, 2 vectors (A, E) or 1 (T)
    flops = dim_ae * pad_ae * 8 * 2 + dim_t * pad_t * 8 + 2000  # + sky lookup, rotation, harmonics, gamma
    bytes_per_event = prepared.gram_ae[0].nbytes + prepared.gram_t[0].nbytes
    print(f"grid {grid.describe()}")
    print(f"two-stage, 1000 prepared events, their draws grouped by event (as a forecast runs them): "
          f"{args.draws / t_sorted:.3g} draws/s (target 1e6) = {args.draws / t_sorted / direct_per_s:.3g} x direct")
    print(f"two-stage, the same {args.draws} draws in random event order: {draws_per_s:.3g} draws/s "
          f"({t_draws:.3f} s)")
    print(f"random events, two stages over all {args.events} at once (ecliptic sky): {t_events_ecl:.3f} s -> "
          f"{args.events / t_events_ecl:.3g} events/s (prepare alone {args.events / t_prepare:.3g}/s; .snr instead "
          "works in cache-sized blocks)")
    print(f"random events via .snr (ICRS sky, fixed rotation to ecliptic): {args.events / t_events:.3g} events/s "
          f"(target 1e5) = {args.events / t_events / direct_per_s:.3g} x direct")
    print(f"direct compute_snr: {direct_per_s:.3g} binaries/s")
    print(f"per draw: ~{flops} flops (Q x for {dim_ae} columns of {pad_ae} for A and E, {dim_t} of {pad_t} for T, "
          f"+ ~2000 for sky, rotation, harmonics) -> {flops * draws_per_s / 1e9:.2f} GFlop/s achieved in random order; "
          f"{bytes_per_event / 1024:.1f} KiB of Gram data per prepared event "
          f"({1000 * bytes_per_event / 2**20:.1f} MiB for 1000 events: beyond L2, so random order waits on L3)")
    print(f"per random event: 16 corners x {grid.gram_ae.shape[-1] + grid.gram_t.shape[-1]} floats = "
          f"{16 * (grid.gram_ae.shape[-1] + grid.gram_t.shape[-1]) * 4 / 1024:.0f} KiB read from the tables")


if __name__ == "__main__":
    main()
