#!/usr/bin/env python
"""Check the Galactic foreground's TDI projection against a simulated isotropic background.

Usage:  python scripts/validate_galactic.py [--quick] [--out validate_galactic]

Simulates an isotropic, unpolarised stochastic background of total one-sided strain
PSD ``S_h = 1e-40 (1e-3 Hz / f)^2`` with lisagwresponse's ``StochasticBackground``
(one ``StochasticPointSource`` per HEALPix pixel, nside = 2) and pytdi's TDI 1.5
X1, Y1, Z1 -> A, E, T on memforecast's static constellation
(``lisaorbits.EqualArmlengthOrbits()`` at t = 0), estimates the A, E, T PSDs by
Welch averaging, and compares them, in third-of-a-decade bands from 1e-4 to 1e-2 Hz,
with the projection ``S_h R`` that ``memforecast.physics.noise.galactic_psd`` applies to
a physical background ``S_h`` (``k S_gal`` for the TN fit, docs/galactic.md; target: every A and
E band within 5 %).

Two runs: 3.2e7 s sampled at 80 s for 1e-4 .. 1e-3 Hz and 3.2e6 s at 8 s for
1e-3 .. 1e-2 Hz (about 15 minutes on one core, 1.7 % statistical error in the lowest
band of each); ``--quick`` runs both ten times shorter (about 2 minutes, 3-5 %
statistical errors: the configuration of the test).
Writes ``galactic_projection.png/.pdf`` and ``galactic_projection.csv`` to ``--out``.
"""

import argparse
import math
import time
from pathlib import Path

import numpy as np

from memforecast.physics import response, validation

QUICK_RUNS = tuple((band, dt, duration / 10.0, segment) for band, dt, duration, segment in validation.STOCHASTIC_RUNS)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="ten times shorter runs (the test's configuration)")
    parser.add_argument("--out", type=Path, default=Path("validate_galactic"))
    args = parser.parse_args()
    constellation = response.constellation_at(0.0)
    start = time.perf_counter()
    runs = QUICK_RUNS if args.quick else validation.STOCHASTIC_RUNS
    check = validation.stochastic_projection_check(constellation, runs=runs, progress=True)
    elapsed = time.perf_counter() - start

    x = response.arm_phase(1e-4)
    low_f = response.sky_averaged_response(1e-4, "A", reduced=False, tdi="1.5") / (x**2 * math.sin(x) ** 2)
    print(f"projection of S_gal into TDI 1.5 A at 1e-4 Hz: {low_f:.4f} x^2 sin^2 x S_gal "
          "(lisaanalysistools: 6, polarisation-summed 3/10 estimate: 7.2)")
    print(f"{'f [Hz]':>9} | {'A meas/pred':>11} {'E meas/pred':>11} {'T meas/pred':>11} | {'1-sigma':>7}")
    for f, ratio, sigma in zip(check["f"], check["ratio"].T, check["sigma"]):
        print(f"{f:9.3e} | {ratio[0]:11.4f} {ratio[1]:11.4f} {ratio[2]:11.4f} | {sigma:7.4f}")
    ae = check["ratio"][:2]
    print(f"A, E: worst band {np.max(np.abs(ae - 1)):.4f} off (target 0.05); mean over bands "
          f"{ae.mean():.4f} +- {np.sqrt(np.sum(check['sigma'] ** 2)) / check['sigma'].size / math.sqrt(2):.4f}; "
          f"{elapsed:.0f} s")

    args.out.mkdir(parents=True, exist_ok=True)
    table = np.column_stack([check["f"], check["ratio"].T, check["sigma"]])
    np.savetxt(args.out / "galactic_projection.csv", table, delimiter=",", fmt="%.6e",
               header="f_hz,ratio_A,ratio_E,ratio_T,sigma", comments="")
    figure(check, runs, args.out)


def figure(check, runs, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 7), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    colours = {"A": "C0", "E": "C1", "T": "C2"}
    for i, ((f, measured, predicted), ((f_lo, f_hi), *_)) in enumerate(zip(check["welch"], runs)):
        inside = (f >= f_lo) & (f < f_hi)  # each run only over the band it is used for
        f, measured, predicted = f[inside], measured[:, inside], predicted[:, inside]
        for j, ch in enumerate(response.CHANNELS):
            top.loglog(f, measured[j], color=colours[ch], alpha=0.35, lw=0.6,
                       label=f"{ch}: lisagwresponse + pytdi (Welch)" if i == 0 else None)
            top.loglog(f, predicted[j], color=colours[ch], lw=1.5, ls="--",
                       label=f"{ch}: S_h x sky-averaged response" if i == 0 else None)
    top.set_xlim(1e-4, 1e-2)
    top.set_ylabel("TDI 1.5 PSD [1/Hz]")
    top.legend(fontsize=7, ncol=2)
    for j, ch in enumerate(response.CHANNELS):
        bottom.errorbar(check["f"], check["ratio"][j], yerr=check["sigma"], fmt="o", ms=3, color=colours[ch], label=ch)
    bottom.axhspan(0.95, 1.05, color="0.9", zorder=0)
    bottom.axhline(1.0, color="k", lw=0.8)
    bottom.set_xscale("log")
    bottom.set_xlabel("frequency [Hz]")
    bottom.set_ylabel("measured / projected")
    bottom.legend(fontsize=7, ncol=3)
    fig.suptitle("Isotropic unpolarised background: simulated TDI PSD vs memforecast's projection", fontsize=9)
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(out / f"galactic_projection.{ext}", dpi=150)


if __name__ == "__main__":
    main()
