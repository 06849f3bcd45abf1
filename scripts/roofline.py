#!/usr/bin/env python
"""Roofline of the grid lookups: this machine's memory bandwidth and FMA peak, and where each stage stands.

Usage:  python scripts/roofline.py [--grid NAME|PATH|synthetic:NAME] [--events 50000] [--draws 1000000]
                                   [--rounds 3] [--sample bench|spread|catalogue] [--quick] [--json OUT]
                                   [--no-previous]

First the machine: a triad ``a = b + s c`` over three 256 MiB float64 arrays (bytes = 3 x 8 per
element; the write-allocate read is not counted) on one thread and on all, and the float32 FMA
peak of one thread (96 independent FMA lanes, 12 chains of 8). The float64 peak is half of it
(the same two 256-bit FMA pipes; on Zen 3 a separate multiply and add run at that rate too).

Then, on the grid, each stage: rate on one thread and on all (wall-clock, and per CPU-second:
the machine is shared), its flops and table bytes per event or draw, the GFlop/s and GB/s it
reaches, and the fraction of the float64/float32 peak and of the triad bandwidth:

* stage 1 (``SNRGrid.prepare``) in cell order, beside the previous stage 1
  (``reference.prepare``: one event, one table row at a time, the caller's order; one thread),
  and the same event repeated (its table rows in cache: the arithmetic's own bound);
* the one-shot pass (``SNRGrid.snr``), beside the same kernel in the caller's order;
* the two-stage path (``SNRGrid.evaluate``; 1000 prepared events, draws grouped by event).

``--grid synthetic:wide-q`` and ``synthetic:modes-22`` time in-memory grids of those named
grids' shapes (none is built here): the default's tables with the q axis extended by the
wide-q nodes (copies of the last q plane), or cut down to the (2,2) mode and the memory (the
slots, packed entries and harmonics of those two modes). Their numbers are not physics, their
sizes and access patterns are. ``mrdv1`` and ``sangria`` differ from the default only in the
noise budget: the same shape, so the default's rates.

Samples: ``bench`` (bench_lookup.py's: M over the grid, q 1-8, |chi| <= 0.8, uniform),
``spread`` (M 10^4.2-10^7.8 Msun, q 1-9.5, |chi| <= 0.95) and ``catalogue`` (the shipped
presets' events, detector frame, as a forecast prepares them). ``--json`` writes every figure
(scripts/bench_all.sh compares them with a stored baseline).
"""

import argparse
import copy
import json
import math
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from memforecast.constants import YEAR_S
from memforecast.grid import get_threads, load_grid, set_threads
from memforecast.grid import kernels
from memforecast.grid.interp import mass_ratio_coordinate
from memforecast.grid.layout import packed_index

try:  # this tree's previous stage 1 (absent from trees before it, which then time their own prepare only)
    from memforecast.grid.reference import prepare as previous_prepare
except ImportError:  # pragma: no cover
    previous_prepare = None

WIDE_Q_EXTRA = (13.5, 18.5, 25.0, 30.0)


# -- the machine ----------------------------------------------------------------------------------
@numba.njit(nogil=True)
def _triad(a, b, c, s, first, last):
    for i in range(first, last):
        a[i] = b[i] + s * c[i]


@numba.njit(fastmath=True, nogil=True, error_model="numpy")
def _fma_chains(acc, x, y, reps):
    for _ in range(reps):
        for j in range(96):
            acc[j] = acc[j] * x + y


def triad_bandwidth(threads, n=1 << 25, repeats=5):
    """Best of ``repeats`` triads over ``threads`` equal ranges [bytes/s] (3 x 8 bytes per element)."""
    a, b, c = np.zeros(n), np.ones(n), np.ones(n)
    _triad(a, b, c, 2.0, 0, 1000)
    best = math.inf
    with ThreadPoolExecutor(threads) as pool:
        for _ in range(repeats):
            start = time.perf_counter()
            list(pool.map(lambda i: _triad(a, b, c, 2.0, n * i // threads, n * (i + 1) // threads), range(threads)))
            best = min(best, time.perf_counter() - start)
    return 3 * 8 * n / best


def fma_peak_f32(repeats=5, reps=2_000_000):
    """float32 FMA peak of one thread [flop/s, an FMA counted as 2]: 96 lanes of independent chains."""
    acc = np.ones(96, dtype=np.float32)
    x, y = np.float32(0.999999), np.float32(1e-7)
    _fma_chains(acc, x, y, 10)
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        _fma_chains(acc, x, y, reps)
        best = min(best, time.perf_counter() - start)
    return 2 * 96 * reps / best


def cpu_key():
    """``vendor-model-family-model-isa`` of this CPU, the key of its baseline file (scripts/baselines/)."""
    info = {}
    with open("/proc/cpuinfo") as f:
        for line in f:
            if ":" in line:
                k, v = (s.strip() for s in line.split(":", 1))
                info.setdefault(k, v)
    flags = info.get("flags", "").split()
    isa = "avx512" if "avx512f" in flags else "avx2" if "avx2" in flags else "sse"
    name = "-".join(info.get("model name", platform.processor() or "cpu").lower().split())
    return f"{name}-f{info.get('cpu family', '?')}m{info.get('model', '?')}-{isa}", info.get("model name", "?")


# -- grids of the named grids' shapes ---------------------------------------------------------------
def _rebuild_tables(g):
    g.intrinsic_tables = g.intrinsic_tables._replace(table_ae=g.gram_ae, table_t=g.gram_t, log_norm=g.log_norm)


def synthetic_wide_q(grid):
    """The default's tables on the wide-q axis: q nodes 13.5, 18.5, 25, 30 added as copies of the last q plane."""
    g = copy.copy(grid)
    extra = len(WIDE_Q_EXTRA)
    g.gram_ae = np.ascontiguousarray(np.concatenate([grid.gram_ae] + [grid.gram_ae[-1:]] * extra))
    g.gram_t = np.ascontiguousarray(np.concatenate([grid.gram_t] + [grid.gram_t[-1:]] * extra))
    g.log_norm = np.ascontiguousarray(np.concatenate([grid.log_norm] + [grid.log_norm[-1:]] * extra))
    g.q = np.concatenate([grid.q, WIDE_Q_EXTRA])
    _rebuild_tables(g)
    g.intrinsic_tables = g.intrinsic_tables._replace(ax_q=mass_ratio_coordinate(g.q))
    return g


def synthetic_modes_22(grid):
    """The default's tables cut down to the (2,2) mode and the memory: modes-22's slots, entries and harmonics."""
    g = copy.copy(grid)
    keep = np.array([0, grid.mode_m.size - 1])  # (2,2) is the first mode, the memory the last
    ext = grid.extrinsic_tables
    groups, tables = {}, {}
    for name, group, table in (("ae", ext.ae, grid.gram_ae), ("t", ext.t, grid.gram_t)):
        slots = np.nonzero(np.isin(group.slot_mode, keep))[0]
        dim, new_dim = group.slot_mode.size, slots.size
        rows, cols = np.triu_indices(new_dim)
        old = np.array([packed_index(slots[i], slots[j], dim) for i, j in zip(rows, cols)])
        n_upper = dim * (dim + 1) // 2
        tables[name] = np.ascontiguousarray(table[..., np.concatenate([old, n_upper + old])])
        slot_mode = np.searchsorted(keep, group.slot_mode[slots]).astype(np.int64)
        memory_start = int(np.nonzero(slot_mode == 1)[0][0])
        groups[name] = group._replace(slot_mode=slot_mode, slot_rank=group.slot_rank[slots].copy(),
                                      memory_start=memory_start)
        modes = slot_mode
        pairs = np.stack([modes[rows], modes[cols]], axis=1)
        groups[name + "_pairs"] = np.ascontiguousarray(np.concatenate([pairs, pairs]), dtype=np.int64)
    g.gram_ae, g.gram_t = tables["ae"], tables["t"]
    g.log_norm = np.ascontiguousarray(grid.log_norm[..., keep])
    g.mode_m = grid.mode_m[keep].copy()
    _rebuild_tables(g)
    g.intrinsic_tables = g.intrinsic_tables._replace(pair_ae=groups["ae_pairs"], pair_t=groups["t_pairs"],
                                                     cubic_norm=grid.intrinsic_tables.cubic_norm[keep].copy())
    g.extrinsic_tables = ext._replace(mode_m=g.mode_m, harm_p=np.ascontiguousarray(ext.harm_p[keep]),
                                      harm_x=np.ascontiguousarray(ext.harm_x[keep]), ae=groups["ae"], t=groups["t"])
    g.layouts = {"AE": _Dims(groups["ae"].slot_mode.size), "T": _Dims(groups["t"].slot_mode.size)}
    return g


class _Dims:
    def __init__(self, size):
        self.size = size


def open_grid(spec):
    """(grid, label): a named grid or file, or ``synthetic:wide-q`` / ``synthetic:modes-22`` of the default."""
    if spec and spec.startswith("synthetic:"):
        name = spec.split(":", 1)[1]
        make = {"wide-q": synthetic_wide_q, "modes-22": synthetic_modes_22}.get(name)
        if make is None:
            sys.exit(f"roofline.py: no synthetic grid {name!r}: give synthetic:wide-q or synthetic:modes-22")
        return make(load_grid(None)), f"{name} (synthetic, in memory: the default's tables in its shape)"
    if spec and not os.path.exists(spec):
        from memforecast.grid.registry import load_grid as load_named
        grid = load_named(spec)
        return grid, spec
    grid = load_grid(spec)
    return grid, "default" if spec is None else spec


# -- samples ------------------------------------------------------------------------------------------
def sample(kind, grid, n, rng):
    if kind == "bench":
        lo, hi = grid.log10_mass[0], grid.log10_mass[-1]
        return (10 ** rng.uniform(lo, hi, n), rng.uniform(1, 8, n), rng.uniform(-0.8, 0.8, n),
                rng.uniform(-0.8, 0.8, n))
    if kind == "spread":
        return (10 ** rng.uniform(4.2, 7.8, n), rng.uniform(1, min(9.5, grid.q[-1]), n), rng.uniform(-0.95, 0.95, n),
                rng.uniform(-0.95, 0.95, n))
    import glob
    import pyarrow.parquet as pq
    root = os.path.join(os.path.dirname(__file__), "..", "catalogs")
    cols = {k: [] for k in ("z", "m1", "m2", "chi1z", "chi2z")}
    for path in sorted(glob.glob(os.path.join(root, "*", "year_*.parquet"))):
        table = pq.read_table(path, columns=list(cols))
        for k in cols:
            cols[k].append(table[k].to_numpy())
    c = {k: np.concatenate(v) for k, v in cols.items()}
    heavy = c["m1"] >= c["m2"]
    q = np.where(heavy, c["m1"] / c["m2"], c["m2"] / c["m1"])
    chi1, chi2 = np.where(heavy, c["chi1z"], c["chi2z"]), np.where(heavy, c["chi2z"], c["chi1z"])
    mass = (c["m1"] + c["m2"]) * (1 + c["z"])
    inside = grid.locate(mass, q, chi1, chi2) == 0
    pick = np.nonzero(inside)[0][:n] if n else np.nonzero(inside)[0]
    return mass[pick], q[pick], chi1[pick], chi2[pick]


def extrinsic(rng, n):
    return dict(distance_mpc=10 ** rng.uniform(3, 5, n), inclination=np.arccos(rng.uniform(-1, 1, n)),
                phase=rng.uniform(0, 2 * math.pi, n), psi=rng.uniform(0, math.pi, n),
                ecliptic_longitude=rng.uniform(0, 2 * math.pi, n),
                ecliptic_latitude=np.arcsin(rng.uniform(-1, 1, n)), t_c=rng.uniform(0, 4 * YEAR_S, n))


def stencil_rows(grid, intrinsic):
    """Mean table rows an event sums, and the distinct rows the whole sample reads (a bound on its traffic)."""
    t = grid.intrinsic_tables
    coords = grid._coordinates(*intrinsic)
    n_rows_total = 0
    seen = set()
    axes = (t.ax_q, t.ax_c1, t.ax_c2)
    cells = [np.clip(np.searchsorted(ax, x, side="right") - 1, 0, ax.size - 2) for ax, x in zip(axes, coords[1:])]
    im = np.clip(np.searchsorted(t.ax_mass, coords[0], side="right") - 1, 0, t.ax_mass.size - 2)
    shape = t.table_ae.shape[:4]
    spans = [(np.maximum(c - 1, 0), np.minimum(c + 2, ax.size - 1)) for c, ax in zip(cells, axes)]
    counts = np.prod([hi - lo + 1 for lo, hi in spans], axis=0) * 2
    n_rows_total = int(counts.sum())
    for e in range(min(im.size, 20000)):
        (a0, a1), (b0, b1), (c0, c1) = ((lo[e], hi[e]) for lo, hi in spans)
        for a in range(a0, a1 + 1):
            for b in range(b0, b1 + 1):
                for c in range(c0, c1 + 1):
                    base = ((a * shape[1] + b) * shape[2] + c) * shape[3] + im[e]
                    seen.add(base)
                    seen.add(base + 1)
    sampled = min(im.size, 20000)
    return n_rows_total / im.size, len(seen) / sampled


# -- timing ------------------------------------------------------------------------------------------
def timed(func):
    wall, cpu = time.perf_counter(), time.process_time()
    func()
    return time.perf_counter() - wall, time.process_time() - cpu


def rounds(cases, n_rounds):
    """Each case ``name: (threads, func, n)`` timed once per round, the cases alternating; per case the
    best wall rate, the median wall rate and the best rate per CPU-second."""
    results = {name: [] for name in cases}
    for _ in range(n_rounds):
        for name, (threads, func, n) in cases.items():
            set_threads(threads)
            results[name].append(timed(func))
    set_threads(None)
    out = {}
    for name, runs in results.items():
        n = cases[name][2]
        walls = sorted(w for w, _ in runs)
        out[name] = {"threads": cases[name][0], "best": n / walls[0], "median": n / walls[len(walls) // 2],
                     "per_cpu_s": n / min(c for _, c in runs) * cases[name][0]}
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default=None)
    parser.add_argument("--events", type=int, default=50_000)
    parser.add_argument("--draws", type=int, default=1_000_000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--sample", default="bench", choices=("bench", "spread", "catalogue"))
    parser.add_argument("--quick", action="store_true", help="fewer events and draws, for scripts/bench_all.sh")
    parser.add_argument("--no-previous", action="store_true", help="skip the previous stage 1 (one thread, slow)")
    parser.add_argument("--no-machine", action="store_true", help="skip the triad and FMA peak")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    if args.quick:
        args.events, args.draws, args.rounds = min(args.events, 20_000), min(args.draws, 400_000), min(args.rounds, 2)
    rng = np.random.default_rng(0)
    all_threads = get_threads()
    key, model = cpu_key()
    report = {"cpu": model, "cpu_key": key, "threads": all_threads, "grid": args.grid or "default",
              "sample": args.sample, "events": args.events, "draws": args.draws, "rounds": args.rounds}
    try:
        report["commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                          cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip()
    except OSError:  # pragma: no cover
        report["commit"] = "?"

    if not args.no_machine:
        report["triad_1"] = triad_bandwidth(1)
        report["triad_all"] = triad_bandwidth(all_threads)
        report["peak_f32"] = fma_peak_f32()
    grid, label = open_grid(args.grid)
    report["grid_label"] = label
    intrinsic = sample(args.sample, grid, args.events, rng)
    n_events = intrinsic[0].size
    ext = extrinsic(rng, n_events)
    shot = (*intrinsic, ext["distance_mpc"], ext["inclination"], ext["phase"], ext["psi"],
            ext["ecliptic_longitude"], ext["ecliptic_latitude"], ext["t_c"])  # as ra, dec
    # warm-up: compiles (or loads) every kernel
    grid.prepare(*(a[:50] for a in intrinsic), warn=False)
    grid.snr(*(a[:50] for a in shot))
    prepared_1000 = grid.prepare(*(a[:1000] for a in intrinsic), warn=False)
    event = np.sort(rng.integers(0, min(1000, n_events), args.draws))
    draws = extrinsic(rng, args.draws)
    grid.evaluate(prepared_1000, event[:100], **{k: v[:100] for k, v in draws.items()})
    if previous_prepare is not None and not args.no_previous:
        previous_prepare(grid, *(a[:10] for a in intrinsic))
    # the same event repeated: its 128 rows stay in cache (the arithmetic's own bound)
    repeated = tuple(np.repeat(a[:1], n_events // 4) for a in intrinsic)

    cases = {
        "stage1_1": (1, lambda: grid.prepare(*intrinsic, warn=False), n_events),
        "stage1_all": (all_threads, lambda: grid.prepare(*intrinsic, warn=False), n_events),
        "stage1_cached_1": (1, lambda: grid.prepare(*repeated, warn=False), repeated[0].size),
        "oneshot_1": (1, lambda: grid.snr(*shot), n_events),
        "oneshot_all": (all_threads, lambda: grid.snr(*shot), n_events),
        "twostage_1": (1, lambda: grid.evaluate(prepared_1000, event, **draws), args.draws),
        "twostage_all": (all_threads, lambda: grid.evaluate(prepared_1000, event, **draws), args.draws),
    }
    if previous_prepare is not None and not args.no_previous:
        cases["stage1_previous_1"] = (1, lambda: previous_prepare(grid, *intrinsic), n_events)
    report["rates"] = rates = rounds(cases, args.rounds)

    p_ae, p_t = grid.gram_ae.shape[-1], grid.gram_t.shape[-1]
    rows_mean, distinct = stencil_rows(grid, intrinsic)
    dim_ae, dim_t = grid.layouts["AE"].size, grid.layouts["T"].size
    stage1_flops = 2 * rows_mean * (p_ae + p_t)
    stage1_bytes = rows_mean * (p_ae + p_t) * 4
    form_flops = 8 * (2 * dim_ae * (dim_ae - 1) // 2 + dim_t * (dim_t - 1) // 2) + 6 * (2 * dim_ae + dim_t)
    report.update(rows_per_event=rows_mean, distinct_rows_per_event=distinct, stage1_flops=stage1_flops,
                  stage1_bytes=stage1_bytes, form_flops=form_flops, row_floats=p_ae + p_t)

    print(f"CPU {model} ({key}); {all_threads} threads; grid {label}: {grid.describe()}")
    if not args.no_machine:
        print(f"machine: triad {report['triad_1'] / 1e9:.1f} GB/s on 1 thread, {report['triad_all'] / 1e9:.1f} GB/s "
              f"on {all_threads}; float32 FMA peak {report['peak_f32'] / 1e9:.1f} GFlop/s per thread (float64 "
              f"{report['peak_f32'] / 2e9:.1f})")
    peak64 = report.get("peak_f32", math.nan) / 2
    peak32 = report.get("peak_f32", math.nan)
    bw = report.get("triad_1", math.nan)
    print(f"sample {args.sample}: {n_events} events; stage 1 sums {rows_mean:.1f} table rows x {p_ae + p_t} float32 "
          f"per event ({stage1_bytes / 1024:.0f} KiB touched, {stage1_flops / 1e3:.0f} kflop float64); the sample "
          f"reads {distinct:.1f} distinct rows per event ({distinct * (p_ae + p_t) * 4 / 1024:.0f} KiB: the least "
          f"memory traffic)")
    header = (f"{'stage':38s} {'thr':>3s} {'best/s':>9s} {'median/s':>9s} {'per CPU-s':>9s} {'flop/unit':>10s} "
              f"{'B/unit':>9s} {'GFlop/s':>8s} {'GB/s':>6s} {'of peak':>8s} {'of BW':>6s}")
    print(header)
    rows = [("stage1_previous_1", "stage 1, previous (row by row, in turn)", stage1_flops, stage1_bytes, peak64),
            ("stage1_1", "stage 1 (cell order, rows shared)", stage1_flops, stage1_bytes, peak64),
            ("stage1_all", "stage 1 (cell order, rows shared)", stage1_flops, stage1_bytes, peak64),
            ("stage1_cached_1", "stage 1, one event repeated (in cache)", stage1_flops, stage1_bytes, peak64),
            ("oneshot_1", "one-shot SNRGrid.snr", stage1_flops + form_flops, stage1_bytes, None),
            ("oneshot_all", "one-shot SNRGrid.snr", stage1_flops + form_flops, stage1_bytes, None),
            ("twostage_1", "two-stage SNRGrid.evaluate (forms)", form_flops, (p_ae + p_t) * 4 * 1000 / args.draws,
             peak32),
            ("twostage_all", "two-stage SNRGrid.evaluate (forms)", form_flops, (p_ae + p_t) * 4 * 1000 / args.draws,
             peak32)]
    roofline = {}
    for name, what, flops, nbytes, peak in rows:
        if name not in rates:
            continue
        r = rates[name]
        per_thread = r["per_cpu_s"] / r["threads"]
        if peak is None:  # one-shot: float64 stage 1 then float32 forms, one after the other
            roof = 1.0 / (stage1_flops / peak64 + form_flops / peak32)
            frac_peak = per_thread / roof
        else:
            frac_peak = per_thread * flops / peak
        gflops = per_thread * flops / 1e9
        gbs = per_thread * nbytes / 1e9
        frac_bw = per_thread * nbytes / bw
        roofline[name] = {"flops": flops, "bytes": nbytes, "gflops": gflops, "gbs": gbs, "fraction_peak": frac_peak,
                          "fraction_bandwidth": frac_bw}
        print(f"{what:38s} {r['threads']:3d} {r['best']:9.3g} {r['median']:9.3g} {r['per_cpu_s']:9.3g} {flops:10.3g} "
              f"{nbytes:9.3g} {gflops:8.1f} {gbs:6.1f} {frac_peak:8.0%} {frac_bw:6.0%}")
    report["roofline"] = roofline
    roof1 = peak64 / stage1_flops
    print(f"roofs per thread: stage 1 at the float64 peak {roof1:.3g} events/s; at the triad bandwidth with no "
          f"reuse {bw / stage1_bytes:.3g} events/s; the forms at the float32 peak {peak32 / form_flops:.3g} draws/s. "
          f"(GB/s and 'of BW' count every table byte an event touches, most of them from cache in cell order.)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
