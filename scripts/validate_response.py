#!/usr/bin/env python
"""Compare the fast static TDI response with lisagwresponse + pytdi on the same h+, hx.

Usage:  python scripts/validate_response.py

For M = 1e5, 1e6, 1e7 Msun and three sky positions (reference binary
otherwise: q = 1.5, chi = 0.4, iota = 1.047, phi_ref = 1, psi = 0.4) it builds
the strain once (SEOBNRv5HM, all modes, 5-term memory), runs it through
lisagwresponse's ``ReadStrain`` link responses and pytdi's TDI 2.0
X2, Y2, Z2 -> A, E, T with the same static constellation
(``lisaorbits.EqualArmlengthOrbits()`` at t = 0), and prints the SNR ratio
fast / time domain and the normalised overlap of the spectra, for the total,
the oscillatory part and the memory (target: ratios within 3 %).
"""

import time

from memforecast.physics import response, validation
from memforecast.physics.params import Binary
from memforecast.physics.snr import prepare_signal

SKIES = [(0.74, 0.29), (3.0, -1.2), (5.0, 0.8)]


def main():
    constellation = response.constellation_at(0.0)
    signal = prepare_signal("SEOBNRv5HM", 1.5, 0.4, 0.4, "all", "all")
    print(f"{'M [Msun]':>9} {'ra':>5} {'dec':>5} | {'SNR_tot td':>10} {'ratio':>9} {'overlap':>9} | "
          f"{'SNR_osc td':>10} {'ratio':>9} | {'SNR_mem td':>10} {'ratio':>9} {'overlap':>9} | {'s':>5}")
    worst = 0.0
    for mass in (1e5, 1e6, 1e7):
        for ra, dec in SKIES:
            start = time.perf_counter()
            binary = Binary.from_equatorial(ra, dec, mass_msun=mass, q=1.5, chi1z=0.4, chi2z=0.4, distance_mpc=1e4,
                                            inclination=1.047, phase=1.0, psi=0.4)
            r = validation.compare_with_time_domain(signal, binary, constellation)
            worst = max(worst, *(abs(r[p]["ratio"] - 1) for p in r))
            print(f"{mass:9.0e} {ra:5.2f} {dec:5.2f} | {r['tot']['snr_td']:10.4g} {r['tot']['ratio']:9.6f} "
                  f"{r['tot']['overlap']:9.6f} | {r['osc']['snr_td']:10.4g} {r['osc']['ratio']:9.6f} | "
                  f"{r['mem']['snr_td']:10.4g} {r['mem']['ratio']:9.6f} {r['mem']['overlap']:9.6f} | "
                  f"{time.perf_counter() - start:5.1f}")
    print(f"worst |SNR ratio - 1| = {100 * worst:.4f} %  (target < 3 %)")


if __name__ == "__main__":
    main()
