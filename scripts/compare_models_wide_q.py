#!/usr/bin/env python
"""SEOBNRv5HM against IMRPhenomTHM beyond q = 10: direct SNR_tot and SNR_mem on the same modes.

Usage:  python scripts/compare_models_wide_q.py [--q 2 5 8 10 13 16 20 25 30] [--masses 1e6]
            [--spins 0,0 0.5,0.3 -0.5,0 0.9,0] [--scan-spin 0.5,0.3 --scan-step 0.5] [--extremes]

Both models are conditioned as the grid's nodes are (:func:`memforecast.physics.waveforms.generate_modes`:
10 cycles before the (2,2) peak, dt = 0.5 M, Planck taper of the first cycle) and restricted to
the modes they share, (2,2), (2,1), (3,3), (4,4) (SEOBNRv5HM here has no (5,5), IMRPhenomTHM no
(3,2), (4,3)), so the memory has the three terms these modes give ("22", "21", "44"). The SNRs
are those of :func:`memforecast.physics.snr.snr_of_signal` (static constellation at t_c = 0, SciRD noise,
TDI 2.0) at a fixed sky position and inclination and d_L = 1e4 Mpc. It prints, per (q, spins,
mass), both models' SNR_tot and SNR_mem and the SEOBNRv5HM / IMRPhenomTHM ratios, then the
spread of the ratios for q <= 10 and q > 10, the waveform generation times, an SEOBNRv5HM scan
in fine q steps along one spin line (its largest step-to-step change of SNR_mem / SNR_tot shows
glitches), and, with --extremes, SEOBNRv5HM at q = 30 with spins +-0.99.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from memforecast.physics.params import Binary
from memforecast.physics.snr import snr_of_signal, tapered_signal
from memforecast.physics.waveforms import generate_modes

COMMON_MODES = ((2, 2), (2, 1), (3, 3), (4, 4))
MODELS = ("SEOBNRv5HM", "IMRPhenomTHM")
SKY = dict(ecliptic_longitude=1.0, ecliptic_latitude=0.3, inclination=math.pi / 3, phase=0.0, psi=0.4,
           distance_mpc=1.0e4, t_c=0.0)


def common_signal(model, q, chi1z, chi2z):
    """The grid's conditioning of ``model``, restricted to :data:`COMMON_MODES`; also the seconds it took."""
    start = time.perf_counter()
    times, raw, taper = generate_modes(model, q, chi1z, chi2z, taper=False, return_taper=True)
    seconds = time.perf_counter() - start
    return tapered_signal(times, {lm: raw[lm] for lm in COMMON_MODES}, taper, model, "common", "all"), seconds


def snrs(signal, mass, q, chi1z, chi2z):
    binary = Binary(mass_msun=float(mass), q=float(q), chi1z=float(chi1z), chi2z=float(chi2z), **SKY)
    snr_tot, snr_mem, _ = snr_of_signal(signal, binary)
    return snr_tot, snr_mem


def spin_pair(text):
    a, b = text.split(",")
    return float(a), float(b)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--q", type=float, nargs="+", default=[2, 5, 8, 10, 13, 16, 20, 25, 30])
    parser.add_argument("--spins", type=spin_pair, nargs="+", default=[(0, 0), (0.5, 0.3), (-0.5, 0), (0.9, 0)],
                        help="chi1z,chi2z pairs")
    parser.add_argument("--masses", type=float, nargs="+", default=[1e6], help="detector-frame total masses [Msun]")
    parser.add_argument("--extra", type=str, nargs="*", default=["1e5:0.5,0.3", "1e7:0.5,0.3"],
                        help="MASS:chi1z,chi2z lines run at every q as well")
    parser.add_argument("--scan-spin", type=spin_pair, default=(0.5, 0.3), help="spin line of the fine q scan")
    parser.add_argument("--scan-step", type=float, default=0.5, help="q step of the scan from 10 to 30 (0: none)")
    parser.add_argument("--scan-mass", type=float, default=1e6)
    parser.add_argument("--extremes", action="store_true", help="SEOBNRv5HM at q = 30 with spins +-0.99")
    args = parser.parse_args()

    cases = [(m, s) for s in args.spins for m in args.masses]
    for item in args.extra:
        mass, spins = item.split(":")
        cases.append((float(mass), spin_pair(spins)))
    signals, seconds = {}, {}
    print(f"{'q':>5} {'chi1z':>6} {'chi2z':>6} {'M':>7} | {'tot SEOB':>9} {'tot Phen':>9} {'ratio':>6} | "
          f"{'mem SEOB':>9} {'mem Phen':>9} {'ratio':>6}")
    rows = []
    for (mass, (c1, c2)) in cases:
        for q in args.q:
            out = {}
            for model in MODELS:
                key = (model, q, c1, c2)
                if key not in signals:
                    signals[key], seconds[key] = common_signal(model, q, c1, c2)
                out[model] = snrs(signals[key], mass, q, c1, c2)
            (ts, ms), (tp, mp) = out["SEOBNRv5HM"], out["IMRPhenomTHM"]
            rows.append((q, c1, c2, mass, ts / tp, ms / mp))
            print(f"{q:5g} {c1:6.2f} {c2:6.2f} {mass:7.0e} | {ts:9.1f} {tp:9.1f} {ts / tp:6.3f} | "
                  f"{ms:9.3f} {mp:9.3f} {ms / mp:6.3f}", flush=True)
    rows = np.array(rows)
    print("\nSEOBNRv5HM / IMRPhenomTHM (same modes), |ratio - 1| over the cases:")
    for label, mask in (("q <= 10", rows[:, 0] <= 10), ("q > 10", rows[:, 0] > 10)):
        if mask.any():
            tot, mem = np.abs(rows[mask, 4] - 1), np.abs(rows[mask, 5] - 1)
            print(f"  {label:8s} n = {mask.sum():3d}: SNR_tot median {np.median(tot):.3f} max {tot.max():.3f}; "
                  f"SNR_mem median {np.median(mem):.3f} max {mem.max():.3f}")
    print("\nwaveform generation [s] (median over spins, per q):")
    for model in MODELS:
        line = ", ".join(f"q={q:g}: {np.median([s for (m, qq, _, _), s in seconds.items() if m == model and qq == q]):.2f}"
                         for q in args.q)
        print(f"  {model}: {line}")
    if args.scan_step > 0:
        c1, c2 = args.scan_spin
        qs = np.arange(10.0, 30.0 + 1e-9, args.scan_step)
        print(f"\nSEOBNRv5HM fine q scan, chi = ({c1}, {c2}), M = {args.scan_mass:.0e}:")
        values = []
        for q in qs:
            signal, sec = common_signal("SEOBNRv5HM", float(q), c1, c2)
            values.append(snrs(signal, args.scan_mass, q, c1, c2))
            print(f"  q = {q:5.2f}: SNR_tot {values[-1][0]:9.2f}  SNR_mem {values[-1][1]:8.4f}  ({sec:.2f} s)", flush=True)
        values = np.array(values)
        for name, col in (("SNR_tot", 0), ("SNR_mem", 1)):
            logs = np.log(values[:, col])
            steps = np.diff(logs)
            curvature = np.diff(logs, 2)
            print(f"  {name}: step-to-step change of log between {steps.min():+.4f} and {steps.max():+.4f}; "
                  f"largest |second difference| {np.abs(curvature).max():.4f} (a glitch shows as one large one)")
    if args.extremes:
        print("\nSEOBNRv5HM at q = 30, spins +-0.99 (grid segment: 10 cycles, dt = 0.5 M):")
        for c1, c2 in ((0.99, 0.99), (0.99, -0.99), (-0.99, 0.99), (-0.99, -0.99), (0.99, 0.0), (-0.99, 0.0)):
            signal, sec = common_signal("SEOBNRv5HM", 30.0, c1, c2)
            ts, ms = snrs(signal, 1e6, 30.0, c1, c2)
            print(f"  chi = ({c1:+.2f}, {c2:+.2f}): {sec:.2f} s, {signal.times.size} samples, "
                  f"SNR_tot {ts:.1f}, SNR_mem {ms:.4f}", flush=True)


if __name__ == "__main__":
    main()
