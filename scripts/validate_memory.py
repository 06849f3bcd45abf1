#!/usr/bin/env python
"""Compare memforecast's (2,0) memory with gwmemory on the same SEOBNRv5HM modes.

Usage:  python scripts/validate_memory.py [--dt 0.1]

For q = 1, 3, 8 and aligned spins 0, +0.6, -0.6 it prints the final memory
offset of both codes, their relative difference (target < 1 %) and the
relative L2 difference of the whole time series (target < 2 %).  Both codes
get the same modes at dt = 0.1 M (gwmemory differentiates with a 2nd-order
np.gradient; memforecast with splines), with the m < 0 modes given to
gwmemory explicitly.
"""

import argparse

import numpy as np

from memforecast.physics.memory import displacement_memory
from memforecast.physics.validation import gwmemory_h20
from memforecast.physics.waveforms import generate_modes


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dt", type=float, default=0.1, help="sampling step [M]")
    args = parser.parse_args()
    print(f"{'q':>4} {'chi':>5} {'h20 final (ours)':>17} {'h20 final (gwmemory)':>21} {'rel. diff':>10} {'rel. L2':>9}")
    worst_final = worst_l2 = 0.0
    for q in (1.0, 3.0, 8.0):
        for chi in (0.0, 0.6, -0.6):
            times, modes = generate_modes("SEOBNRv5HM", q, chi, chi, dt=args.dt, taper=False)
            ours = displacement_memory(times, modes)
            theirs = gwmemory_h20(times, modes)
            final = ours[-1] / theirs[-1] - 1.0
            l2 = np.linalg.norm(ours - theirs) / np.linalg.norm(theirs)
            worst_final, worst_l2 = max(worst_final, abs(final)), max(worst_l2, l2)
            print(f"{q:4.0f} {chi:5.1f} {ours[-1]:17.6e} {theirs[-1]:21.6e} {final:10.2e} {l2:9.2e}")
    print(f"worst |final offset difference| = {100 * worst_final:.3f} %  (target < 1 %)")
    print(f"worst relative L2 difference     = {100 * worst_l2:.3f} %  (target < 2 %)")


if __name__ == "__main__":
    main()
