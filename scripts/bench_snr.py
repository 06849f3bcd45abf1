#!/usr/bin/env python
"""Benchmark: direct compute_snr for one binary (SEOBNRv5HM, all modes), and where the time goes.

Usage:  python scripts/bench_snr.py [--repeats 20] [--mass 1e6]

Prints the median wall time per binary after warm-up (target: < 1 s on a
2-core machine), the share of each stage, and the ratio of a full call to a
call that reuses the waveform (as the grid builder does for every mass).
"""

import argparse
import math
import statistics
import time

from memforecast.physics import memory, response, snr
from memforecast.physics.params import Binary
from memforecast.physics.waveforms import generate_modes


def timed(func, repeats):
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--mass", type=float, default=1e6)
    args = parser.parse_args()
    ref = dict(mass_msun=args.mass, q=1.5, chi1z=0.4, chi2z=0.4, distance_mpc=1e4, inclination=math.pi / 3,
               phase=1.0, psi=0.0, ra=0.74, dec=0.29)

    def full_call():
        snr.prepare_signal.cache_clear()
        return snr.compute_snr(**ref)

    full_call()  # warm-up: imports, numba/pyseobnr compilation, astropy tables
    t_full = timed(full_call, args.repeats)
    t_cached = timed(lambda: snr.compute_snr(**ref), args.repeats)

    # stages
    t_wave = timed(lambda: generate_modes("SEOBNRv5HM", 1.5, 0.4, 0.4, taper=False, return_taper=True), args.repeats)
    times, modes, _ = generate_modes("SEOBNRv5HM", 1.5, 0.4, 0.4, taper=False, return_taper=True)
    t_memory = timed(lambda: memory.memory_rate(times, modes), args.repeats)
    signal = snr.prepare_signal("SEOBNRv5HM", 1.5, 0.4, 0.4)
    binary = Binary.from_equatorial(0.74, 0.29, **{k: v for k, v in ref.items() if k not in ("ra", "dec")})
    grid = snr.frequency_grid(signal.times.size, signal.dt, binary.mass_msun)
    t_fft = timed(lambda: snr.polarization_spectra(signal, binary, grid), args.repeats)
    constellation = response.constellation_at(0.0)
    k, u, v = response.sky_basis(binary.ecliptic_longitude, binary.ecliptic_latitude)
    t_resp = timed(lambda: response.tdi_transfer(grid.f_hz, k, u, v, constellation), args.repeats)
    t_noise = timed(lambda: snr.noise_psd_reduced(grid.f_hz), args.repeats)
    t_sky = timed(lambda: Binary.from_equatorial(0.74, 0.29, **{k: v for k, v in ref.items() if k not in ("ra", "dec")}),
                  args.repeats)
    t_orbit = timed(lambda: response.constellation_at(0.0), args.repeats)

    print(f"compute_snr, SEOBNRv5HM all modes, M = {args.mass:g} Msun, median of {args.repeats} after warm-up")
    print(f"  full call (new waveform)     {t_full * 1e3:8.1f} ms   target < 1000 ms   -> {1.0 / t_full:6.1f} binaries/s")
    print(f"  waveform reused (cached)     {t_cached * 1e3:8.1f} ms   ratio full/cached = {t_full / t_cached:5.1f}")
    print(f"  frequency points             {grid.f_hz.size:8d}        (FFT length {grid.n_fft}, {grid.low_mf.size} direct-sum points)")
    print("  stages:")
    stages = [("waveform (pyseobnr)", t_wave), ("memory rate (splines)", t_memory),
              ("mode sum + FFTs", t_fft), ("TDI transfer functions", t_resp), ("noise PSDs", t_noise),
              ("sky conversion (astropy)", t_sky), ("orbits (lisaorbits)", t_orbit)]
    for name, t in stages:
        print(f"    {name:28s} {t * 1e3:8.2f} ms   {100 * t / t_full:5.1f} % of a full call")


if __name__ == "__main__":
    main()
