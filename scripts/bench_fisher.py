#!/usr/bin/env python
"""Benchmark: one Fisher matrix with all twelve parameters, after warm-up, and where its time goes.

    python scripts/bench_fisher.py [--repeats 5]

Every repeat clears the waveform cache, so all waveforms are regenerated (the base one and, for
q, chi1z, chi2z, four per parameter with the step check or two without).  Printed beside
compute_snr of the same binary (one waveform), measured in the same run: there is no earlier
Fisher implementation to compare with.
"""

import argparse
import statistics
import time

from memforecast.physics import fisher, snr
from memforecast.physics.params import REFERENCE_BINARY

REFERENCE = dict(REFERENCE_BINARY)  # the paper's reference binary


def timed(call, repeats):
    times, stages = [], []
    for _ in range(repeats):
        snr.prepare_signal.cache_clear()
        start = time.perf_counter()
        result = call()
        times.append(time.perf_counter() - start)
        stages.append(getattr(result, "timings", {}))
    return statistics.median(times), stages


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    fisher.fisher_matrix(**REFERENCE)  # warm-up: imports, numba and pyseobnr compilation, astropy tables
    t_full, stages = timed(lambda: fisher.fisher_matrix(**REFERENCE), args.repeats)
    t_nocheck, _ = timed(lambda: fisher.fisher_matrix(**REFERENCE, check_steps=False), args.repeats)
    t_extrinsic, _ = timed(lambda: fisher.fisher_matrix(**REFERENCE, fix=fisher.INTRINSIC), args.repeats)
    t_snr, _ = timed(lambda: snr.compute_snr(**REFERENCE), args.repeats)
    print(f"reference binary, SEOBNRv5HM all modes, median of {args.repeats} after warm-up, waveform cache cleared")
    print(f"  fisher_matrix, 12 parameters, step check (13 waveforms)   {t_full:8.3f} s")
    print(f"  fisher_matrix, 12 parameters, no step check (7 waveforms) {t_nocheck:8.3f} s")
    print(f"  fisher_matrix, q and spins fixed (1 waveform)             {t_extrinsic:8.3f} s")
    print(f"  compute_snr (1 waveform), for comparison                  {t_snr:8.3f} s")
    print("  stages of the full matrix (median):")
    for key in stages[0]:
        print(f"    {key:40s} {statistics.median(s[key] for s in stages):8.3f} s")


if __name__ == "__main__":
    main()
