#!/usr/bin/env python
"""The direct SNR with a data gap on the analysed segment, beside the forecast's gap rule.

    python scripts/gaps_masked_segment.py [--masses 1e5 1e6 1e7] [--edges]

For each mass (detector frame; the paper's reference binary otherwise, q = 1.5, chi = 0.4,
d_L = 10 Gpc) it computes ``compute_snr(..., gaps_s=...)`` with a gap over the merger, over the
early inspiral, over the late inspiral and just after the ringdown, and prints the ratios
``SNR / SNR(no gap)`` beside what the forecast's rule gives (:func:`memforecast.physics.gaps.apply_rule`).
``--edges`` also scans a gap's edge across the merger (the merger window's limits,
docs/gaps.md §3).  Its output is the table of docs/gaps.md §4.
"""

import argparse

import numpy as np

from memforecast.physics import gaps
from memforecast.constants import MSUN_S
from memforecast.physics.params import REFERENCE_BINARY
from memforecast.physics.snr import compute_snr, prepare_signal

BIG = 1e9  # [s], a gap edge far outside every segment


def scenarios(t_start_m, t_end_m):
    """Named gaps [M] relative to the peak, from the segment's bounds [M]."""
    return {
        "merger [-100, +100] M": (-100.0, 100.0),
        "early inspiral (first half)": (t_start_m - 10.0, 0.5 * t_start_m),
        "late inspiral [t0/2, -200 M]": (0.5 * t_start_m, -200.0),
        "after ringdown [+100 M, end)": (100.0, t_end_m + BIG),
        "whole segment": (t_start_m - 10.0, t_end_m + 10.0),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--masses", type=float, nargs="+", default=[1e5, 1e6, 1e7])
    parser.add_argument("--edges", action="store_true", help="scan a gap edge across the merger")
    parser.add_argument("--profile", action="store_true",
                        help="print the table memforecast.physics.gaps.PROFILE (fraction of SNR_tot^2 before t) instead")
    args = parser.parse_args()
    if args.profile:
        print_profile()
        return
    binary = dict(REFERENCE_BINARY)
    signal = prepare_signal(q=binary["q"], chi1z=binary["chi1z"], chi2z=binary["chi2z"])
    t_start_m, t_end_m = float(signal.times[0]), float(signal.times[-1])
    print(f"segment [{t_start_m:.0f}, {t_end_m:.0f}] M; merger window of the rule "
          f"[{gaps.MERGER_WINDOW_M[0]:g}, {gaps.MERGER_WINDOW_M[1]:g}] M")
    print(f"{'M [Msun]':>9}  {'gap':<30} {'gap [s]':>22}  {'tot/tot0':>8} {'mem/mem0':>8}   "
          f"{'rule tot':>8} {'rule mem':>8}")
    for mass in args.masses:
        binary["mass_msun"] = mass
        m_s = mass * MSUN_S
        base = compute_snr(**binary)
        rows = list(scenarios(t_start_m, t_end_m).items())
        if args.edges:
            rows += [(f"edge: gap from {e:+g} M on", (e, t_end_m + BIG)) for e in (-1000, -500, -300, -200, -100, -50, 0, 50)]
            rows += [(f"edge: gap until {e:+g} M", (t_start_m - BIG, e)) for e in (-300, -100, -50, 0, 50, 100, 200)]
        for name, (a, b) in rows:
            gap_s = (a * m_s, b * m_s)
            r = compute_snr(**binary, gaps_s=[gap_s])
            keep_tot, keep_mem = gaps.apply_rule(np.array([1.0]), np.array([1.0]), np.array([0.0]),
                                                 np.array([t_start_m * m_s]), np.array([t_end_m * m_s]),
                                                 np.array([mass]), [np.array([gap_s])], [0])[:2]
            shown = f"[{max(a * m_s, -9.99e8):.3g}, {min(b * m_s, 9.99e8):.3g}]"
            print(f"{mass:9.0e}  {name:<30} {shown:>22}  {r.snr_tot / base.snr_tot:8.3f} "
                  f"{r.snr_mem / base.snr_mem:8.3f}   {keep_tot[0]:8.3f} {keep_mem[0]:8.3f}")
        print(f"{'':9}  (no gap: SNR_tot {base.snr_tot:.1f}, SNR_mem {base.snr_mem:.2f}; segment "
              f"{t_start_m * m_s / 3600:.2f} h to {t_end_m * m_s / 3600:+.3f} h)")


def print_profile():
    """The rows of memforecast.physics.gaps.PROFILE: the fraction of SNR_tot^2 before t, from one-sided gaps.

    ``[1 - (SNR_tot, gap over (-inf, t])^2 / SNR_tot^2 + (SNR_tot, gap over [t, inf))^2 / SNR_tot^2] / 2``:
    each gap's taper reaches one taper length past its edge, and the mean of the two centres it.
    """
    binary = dict(REFERENCE_BINARY)
    signal = prepare_signal(q=binary["q"], chi1z=binary["chi1z"], chi2z=binary["chi2z"])
    t_start_m = float(signal.times[0])
    print("PROFILE = (")
    for log_mass in gaps.PROFILE_LOG10_MASS:
        binary["mass_msun"] = 10.0 ** log_mass
        m_s = binary["mass_msun"] * MSUN_S
        base = compute_snr(**binary).snr_tot
        row = []
        for x in gaps.PROFILE_TIMES:
            t_m = x * abs(t_start_m) if x < 0 else x
            until = compute_snr(**binary, gaps_s=[(t_start_m * m_s - BIG, t_m * m_s)]).snr_tot
            after = compute_snr(**binary, gaps_s=[(t_m * m_s, BIG)]).snr_tot if x > -1.0 else 0.0
            # the tapers reach tau outside each gap: the two one-sided gaps, averaged, centre the edge at t
            row.append(0.5 * (1.0 - (until / base) ** 2 + (after / base) ** 2))
        row = np.clip(np.maximum.accumulate(np.clip(row, 0.0, 1.0)), 0.0, 1.0)  # a cumulative fraction
        row[0] = 0.0
        print("    (" + ", ".join(f"{v:.4f}" for v in row) + f"),  # log10 M = {log_mass:g}")
    print(")")


if __name__ == "__main__":
    main()
