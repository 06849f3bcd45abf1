#!/usr/bin/env python
"""Throughput of grid lookups, the production kernel beside the previous one, measured in one run.

Usage:  python scripts/bench_lookup.py [--grid PATH] [--draws 2000000] [--events 200000] [--direct 10] [--rounds 5]

After JIT warm-up:
  * two-stage path: 1000 events prepared once, then random extrinsic draws grouped by
    event (as a forecast runs them): the production kernel (packed Hermitian form over
    blocks of draws) on one thread and on all threads, and the previous kernel
    (memforecast.grid.reference, one draw at a time, single-threaded) on the same draws,
    in --rounds alternating rounds (best of each, and the median for one thread);
    targets: >= 5e6 draws/s on one thread and >= 4x the previous kernel;
  * the same draws in random event order (grouped by the production path), on all threads;
  * the oscillatory-only pass (SNRGrid.evaluate_osc: the same kernel, the memory's harmonics zeroed) on
    the same draws beside SNRGrid.evaluate, alternating, on one thread; a forecast runs it on the draws
    with SNR_mem > 3 only (their share is printed for these draws);
  * stage 1 alone (SNRGrid.prepare, events in cell order) on one thread and on all, beside the previous
    stage 1 (memforecast.grid.reference.prepare: one event and one table row at a time, the caller's
    order, one thread), alternating; targets: >= 3e5 events/s on one thread (out of reach here, see
    scripts/roofline.py and docs/performance.md);
  * random one-shot events through SNRGrid.snr beside the previous one-shot path
    (memforecast.grid.reference.snr_blocks), alternating, on one thread and on all threads;
  * direct compute_snr (SEOBNRv5HM, new waveform each time) for the ratios (--direct 0 skips it).
It prints the flops and bytes per draw and per event, the rates they allow, and the
largest relative difference between the two kernels' SNRs.  Rates are wall-clock; on
a shared machine, the per-thread CPU-time rate is printed beside them.
"""

import argparse
import math
import time

import numpy as np

from memforecast.constants import YEAR_S
from memforecast.grid import get_threads, load_grid, reference, set_threads
from memforecast.grid.kernels import DRAW_BLOCK
from roofline import fma_peak_f32  # scripts/roofline.py: this machine's float32 FMA peak, measured



def random_extrinsic(rng, n):
    return dict(distance_mpc=10 ** rng.uniform(3, 5, n), inclination=np.arccos(rng.uniform(-1, 1, n)),
                phase=rng.uniform(0, 2 * math.pi, n), psi=rng.uniform(0, math.pi, n),
                ecliptic_longitude=rng.uniform(0, 2 * math.pi, n),
                ecliptic_latitude=np.arcsin(rng.uniform(-1, 1, n)), t_c=rng.uniform(0, 4 * YEAR_S, n))


def random_intrinsic(rng, grid, n):
    lo, hi = grid.log10_mass[0], grid.log10_mass[-1]
    return (10 ** rng.uniform(lo, hi, n), rng.uniform(1, 8, n), rng.uniform(-0.8, 0.8, n), rng.uniform(-0.8, 0.8, n))


def best_of(func, repeats=3):
    """Best wall time and the CPU time of that run."""
    best = (math.inf, math.inf)
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        func()
        best = min(best, (time.perf_counter() - wall, time.process_time() - cpu))
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default=None)
    parser.add_argument("--draws", type=int, default=2_000_000)
    parser.add_argument("--events", type=int, default=200_000)
    parser.add_argument("--direct", type=int, default=10, help="direct compute_snr calls for the ratio")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of (production, previous) timings")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    grid = load_grid(args.grid)
    all_threads = get_threads()
    warm = grid.prepare(*random_intrinsic(rng, grid, 10))
    grid.evaluate(warm, np.arange(10), **random_extrinsic(rng, 10))
    reference.evaluate(grid, warm, np.arange(10), **random_extrinsic(rng, 10))
    reference.prepare(grid, *random_intrinsic(rng, grid, 10))
    grid.snr(*random_intrinsic(rng, grid, 10), *random_extrinsic(rng, 10).values())

    prepared = grid.prepare(*random_intrinsic(rng, grid, 1000))
    event = np.sort(rng.integers(0, 1000, args.draws))
    extrinsic = random_extrinsic(rng, args.draws)
    # rounds alternate the kernels, so that a busy spell of the shared machine slows all of them
    runs = {1: [], all_threads: [], "previous": []}
    for _ in range(args.rounds):
        for threads in sorted({1, all_threads}):
            set_threads(threads)
            runs[threads].append(best_of(lambda: grid.evaluate(prepared, event, **extrinsic), repeats=2))
        set_threads(None)
        runs["previous"].append(best_of(lambda: reference.evaluate(grid, prepared, event, **extrinsic), repeats=1))
    threads_of = {1: 1, all_threads: all_threads, "previous": 1}
    rates = {k: (args.draws / min(v)[0], args.draws / min(v)[1] * threads_of[k]) for k, v in runs.items()}
    median_one = args.draws / sorted(wall for wall, _ in runs[1])[len(runs[1]) // 2]
    tot, mem = grid.evaluate(prepared, event, **extrinsic)
    ref_tot, ref_mem = reference.evaluate(grid, prepared, event, **extrinsic)
    diff = max(np.nanmax(np.abs(tot / ref_tot - 1)), np.nanmax(np.abs(mem / ref_mem - 1)))
    loud = (ref_tot > 1) & (ref_mem > 1)
    diff_loud = max(np.max(np.abs(tot[loud] / ref_tot[loud] - 1)), np.max(np.abs(mem[loud] / ref_mem[loud] - 1)))
    order = rng.permutation(args.draws)
    shuffled = {k: v[order] for k, v in extrinsic.items()}
    wall_random, _ = best_of(lambda: grid.evaluate(prepared, event[order], **shuffled))

    osc_runs = {"evaluate": [], "evaluate_osc": []}
    set_threads(1)
    for _ in range(args.rounds):
        osc_runs["evaluate"].append(best_of(lambda: grid.evaluate(prepared, event, **extrinsic), repeats=1))
        osc_runs["evaluate_osc"].append(best_of(lambda: grid.evaluate_osc(prepared, event, **extrinsic), repeats=1))
    set_threads(None)
    osc_median = {k: sorted(v)[len(v) // 2] for k, v in osc_runs.items()}
    loud_share = float(np.mean(mem > 3))

    intrinsic = random_intrinsic(rng, grid, args.events)
    ext = random_extrinsic(rng, args.events)
    ra, dec = rng.uniform(0, 2 * math.pi, args.events), np.arcsin(rng.uniform(-1, 1, args.events))
    stage1 = {k: [] for k in ("production 1", "production all", "previous 1")}
    for _ in range(args.rounds):
        for threads in sorted({1, all_threads}):
            set_threads(threads)
            stage1["production 1" if threads == 1 else "production all"].append(
                best_of(lambda: grid.prepare(*intrinsic, warn=False), repeats=1))
        set_threads(None)
        stage1["previous 1"].append(best_of(lambda: reference.prepare(grid, *intrinsic), repeats=1))
    if all_threads == 1:
        stage1["production all"] = stage1["production 1"]
    stage1_rate = {k: (args.events / min(v)[0], args.events / min(v)[1]) for k, v in stage1.items()}
    t_prepare = args.events / stage1_rate["production all"][0]
    one_shot = (*intrinsic, ext["distance_mpc"], ext["inclination"], ext["phase"], ext["psi"], ra, dec, ext["t_c"])
    # the one-shot pass beside the previous one (reference.snr_blocks: prepare, then evaluate with one
    # block per draw, 1024 events at a time), alternating, on one thread and on all
    shots = {(k, t): [] for k in ("production", "previous") for t in sorted({1, all_threads})}
    for _ in range(args.rounds):
        for threads in sorted({1, all_threads}):
            set_threads(threads)
            shots["production", threads].append(best_of(lambda: grid.snr(*one_shot), repeats=1))
            shots["previous", threads].append(best_of(lambda: reference.snr_blocks(grid, *one_shot), repeats=1))
    set_threads(None)
    shot_rate = {k: (args.events / min(v)[0], args.events / sorted(w for w, _ in v)[len(v) // 2]) for k, v in
                 shots.items()}
    t_events = args.events / shot_rate["production", all_threads][0]

    direct_per_s = math.nan
    if args.direct:
        from memforecast.physics.snr import compute_snr, prepare_signal

        compute_snr(1e6, 1.5, 0.4, 0.4, 1e4, 1.0, 1.0, 0.0, ra=0.74, dec=0.29)
        start = time.perf_counter()
        for i in range(args.direct):
            prepare_signal.cache_clear()
            compute_snr(float(intrinsic[0][i]), float(intrinsic[1][i]), float(intrinsic[2][i]),
                        float(intrinsic[3][i]), 1e4, 1.0, 1.0, 0.0, ra=0.74, dec=0.29)
        direct_per_s = args.direct / (time.perf_counter() - start)

    dim_ae, dim_t = grid.layouts["AE"].size, grid.layouts["T"].size
    # packed Hermitian form: 4 FMA (8 flops) per stored off-diagonal entry and channel column
    form_flops = 8 * (2 * dim_ae * (dim_ae - 1) // 2 + dim_t * (dim_t - 1) // 2) + 6 * (2 * dim_ae + dim_t)
    previous_flops = 8 * (2 * dim_ae * 24 + dim_t * 16)  # full padded Q x of the previous kernel
    # coefficients (8 per slot-channel), sky lookup (8 rows x 4-term sums), mode factors, geometry
    pre_flops = 8 * (2 * dim_ae + dim_t) + 8 * grid.sky[0].shape[2] + 20 * grid.mode_m.size + 250
    bytes_event = prepared.gram_ae[0].nbytes + prepared.gram_t[0].nbytes
    # stage 1 reads up to 4 x 4 x 4 nodes along q and the spins (the matrices' cubic) x 2 masses
    table_rows = 4 * 4 * 4 * 2
    table_bytes = table_rows * (grid.gram_ae.shape[-1] + grid.gram_t.shape[-1]) * 4
    one, many, previous = rates[1], rates[all_threads], rates["previous"]
    CORE_PEAK_FLOPS = fma_peak_f32()
    print(f"grid {grid.describe()}")
    print(f"two-stage, 1000 prepared events, draws grouped by event, blocks of {DRAW_BLOCK} draws per event:")
    print(f"  production kernel, 1 thread:  {one[0]:.3g} draws/s wall, {one[1]:.3g} per CPU-second (target 5e6); "
          f"median of {args.rounds} rounds {median_one:.3g}")
    print(f"  production kernel, {all_threads} threads: {many[0]:.3g} draws/s wall, {many[1]:.3g} per CPU-second")
    print(f"  previous kernel, 1 thread:    {previous[0]:.3g} draws/s wall, {previous[1]:.3g} per CPU-second")
    print(f"  speed-up on one thread: {one[0] / previous[0]:.2f}x wall, {one[1] / previous[1]:.2f}x CPU (target 4x); "
          f"all threads {many[0] / previous[0]:.2f}x wall")
    print(f"  largest relative SNR difference to the previous kernel (float32 preamble and sums): {diff_loud:.2g} "
          f"where both SNRs > 1; {diff:.2g} over all draws (at SNRs far below any threshold)")
    print(f"  same draws in random event order (grouped by a counting sort), {all_threads} threads: "
          f"{args.draws / wall_random:.3g} draws/s")
    print(f"  oscillatory pass (evaluate_osc), 1 thread, median of {args.rounds} alternating rounds: "
          f"{args.draws / osc_median['evaluate_osc'][0]:.3g} draws/s wall ({args.draws / osc_median['evaluate_osc'][1]:.3g}"
          f" per CPU-second) beside evaluate's {args.draws / osc_median['evaluate'][0]:.3g} "
          f"({args.draws / osc_median['evaluate'][1]:.3g}); {100 * loud_share:.2f} % of these draws have SNR_mem > 3")
    print(f"per draw: {form_flops} flops in the Hermitian forms (the previous Q x: {previous_flops}) + ~{pre_flops} "
          f"scalar-ish flops of geometry, sky lookup and coefficients; the forms alone at the float32 peak of one "
          f"core ({CORE_PEAK_FLOPS / 1e9:.0f} GFlop/s) allow {CORE_PEAK_FLOPS / form_flops:.3g} draws/s; achieved "
          f"{form_flops * one[1] / 1e9:.1f} GFlop/s of form flops per CPU-second")
    print(f"per prepared event: {bytes_event / 1024:.2f} KiB of packed float32 Gram data "
          f"({1000 * bytes_event / 2**20:.1f} MiB for 1000 events)")
    print(f"stage 1 (prepare, cell order), {args.events} random events, best of {args.rounds} rounds (events/s wall, "
          f"per CPU-second): 1 thread {stage1_rate['production 1'][0]:.3g}, {stage1_rate['production 1'][1]:.3g}; "
          f"{all_threads} threads {stage1_rate['production all'][0]:.3g}; previous (reference.prepare, 1 thread) "
          f"{stage1_rate['previous 1'][0]:.3g}, {stage1_rate['previous 1'][1]:.3g}: "
          f"{stage1_rate['production 1'][0] / stage1_rate['previous 1'][0]:.2f}x on one thread")
    print(f"  each event reads up to {table_rows} table rows (the matrices' cubic along q and the spins, "
          f"linear in mass; docs/grid.md §6) x {grid.gram_ae.shape[-1] + grid.gram_t.shape[-1]} float32 = "
          f"{table_bytes / 1024:.0f} KiB of tables, in cell order mostly from cache "
          f"({table_bytes * args.events / t_prepare / 1e9:.1f} GB/s touched)")
    print(f"one-shot SNRGrid.snr, {args.events} random events (ICRS sky), one draw each, both stages in one pass "
          f"(best of {args.rounds} rounds, median in brackets; target >= 2e5 events/s on one thread):")
    for threads in sorted({1, all_threads}):
        now, before = shot_rate["production", threads], shot_rate["previous", threads]
        print(f"  {threads} thread{'s' if threads > 1 else ''}: {now[0]:.3g} ({now[1]:.3g}) events/s; previous "
              f"(prepare, then evaluate one draw per block, 1024 events at a time) {before[0]:.3g} ({before[1]:.3g}); "
              f"{now[0] / before[0]:.2f}x")
    if args.direct:
        print(f"  {args.events / t_events / direct_per_s:.3g} x direct on {all_threads} threads")
    print(f"direct compute_snr: {direct_per_s:.3g} binaries/s")


if __name__ == "__main__":
    main()
