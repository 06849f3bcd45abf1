#!/usr/bin/env python
"""The Fisher studies of docs/fisher.md: reference and appendix binaries, distance-inclination
correlation with and without memory, and the Fisher matrix against an emcee posterior.

    python scripts/fisher_studies.py [--part reference|degeneracy|sampler|all] [--steps N]

The sampler part runs emcee (``pip install emcee``) on the noise-free likelihood of the extrinsic
set (ln d_L, cos iota, phi_ref, psi, time shift, gamma; mass, q, spins and sky known) at a series of
distances and inclinations, and prints the ratio of each posterior width to its Fisher error.
"""

import argparse
import math

import numpy as np

from memforecast.physics import fisher, snr
from memforecast.physics.params import REFERENCE_BINARY
from memforecast.population.stats import amplitude_precision

REFERENCE = dict(REFERENCE_BINARY)  # the paper's reference binary
APPENDIX = dict(mass_msun=1e6, q=1.5, chi1z=0.7, chi2z=0.7, distance_mpc=6e4, inclination=math.pi / 2, phase=1.0,
                psi=0.0, ra=3.45, dec=0.44)
KNOWN = ("ln_mass", "q", "chi1z", "chi2z", "ecliptic_longitude", "sin_ecliptic_latitude")


def reference_part():
    for label, binary in (("reference point", REFERENCE), ("appendix binary", APPENDIX)):
        r = fisher.fisher_matrix(**binary)
        top = sorted(r.gamma_correlations().items(), key=lambda kv: -abs(kv[1]))[:4]
        print(f"{label}: SNR_tot {r.snr_tot:.1f}, SNR_mem {r.snr_mem:.3f}; delta_gamma marginalised "
              f"{r.delta_gamma:.4f}, fixed {r.delta_gamma_fixed:.4f} (1/SNR_mem), law {amplitude_precision(r.snr_mem):.4f}; "
              f"condition {r.condition_number:.3g}; step halving moves delta_gamma by "
              f"{100 * r.step_check['sigma']['gamma']:.2f} %")
        print("   most correlated with gamma: " + ", ".join(f"{p} {c:+.3f}" for p, c in top))


def degeneracy_part():
    print(f"{'modes':>5s} {'M [Msun]':>9s} {'iota':>6s} {'SNR_tot':>9s} {'SNR_mem':>8s} {'rho(lnd,cosi) osc':>18s} "
          f"{'with mem':>9s} {'s(lnd) osc':>11s} {'with mem':>9s} {'s(cosi) osc':>12s} {'with mem':>9s}")
    for modes, mass, iota in ((m, mass, iota) for m in ("all", "22") for mass in (1e5, 1e6, 1e7, 3e7)
                              for iota in (0.2, 0.4, math.pi / 3)):
        if True:
            binary = {**REFERENCE, "mass_msun": mass, "inclination": iota, "modes": modes}
            try:
                without = fisher.fisher_matrix(**binary, memory=False, check_steps=False)
                with_memory = fisher.fisher_matrix(**binary, check_steps=False)
            except fisher.InputError as error:
                print(f"{modes:>5s} {mass:9.0e} {iota:6.3f} refused: {error}")
                continue
            print(f"{modes:>5s} {mass:9.0e} {iota:6.3f} {with_memory.snr_tot:9.1f} {with_memory.snr_mem:8.2f} "
                  f"{without.correlation_of('ln_distance', 'cos_inclination'):18.4f} "
                  f"{with_memory.correlation_of('ln_distance', 'cos_inclination'):9.4f} "
                  f"{without.sigma['ln_distance']:11.4g} {with_memory.sigma['ln_distance']:9.4g} "
                  f"{without.sigma['cos_inclination']:12.4g} {with_memory.sigma['cos_inclination']:9.4g}")


def sampler_part(n_steps, distances, inclinations):
    import emcee

    print("posterior width / Fisher error of each parameter, and the largest difference of the correlations")
    print(f"{'d_L [Mpc]':>10s} {'iota':>6s} {'SNR_tot':>8s} {'SNR_mem':>8s} "
          + " ".join(f"{p:>15s}" for p in fisher.EXTRINSIC) + "   max |rho_mc - rho_F|")
    for iota in inclinations:
        for distance in distances:
            binary = {**REFERENCE, "distance_mpc": distance, "inclination": iota}
            b, signal, _ = snr.binary_signal(**binary)
            channels = snr.channel_signals(signal, b)
            model = fisher.ExtrinsicModel(signal, b, channels)
            r = fisher.fisher_matrix(**binary, fix=KNOWN)
            rng = np.random.default_rng(1)
            start = rng.multivariate_normal(model.theta0, r.covariance, size=32)
            start[:, 1] = np.clip(start[:, 1], -0.999, 0.999)
            sampler = emcee.EnsembleSampler(32, 6, model.log_likelihood)
            sampler.run_mcmc(start, n_steps, progress=False)
            chain = sampler.get_chain(discard=n_steps // 4, flat=True)
            ratios = chain.std(axis=0) / np.array([r.sigma[p] for p in fisher.EXTRINSIC])
            corr = np.max(np.abs(np.corrcoef(chain.T) - r.correlation))
            print(f"{distance:10.3g} {iota:6.3f} {r.snr_tot:8.1f} {r.snr_mem:8.2f} " + " ".join(f"{x:15.3f}" for x in ratios)
                  + f"   {corr:.3f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("reference", "degeneracy", "sampler", "all"), default="all")
    parser.add_argument("--steps", type=int, default=2000, help="emcee steps per walker (32 walkers)")
    parser.add_argument("--distances", type=float, nargs="+", default=[1e4, 5e4, 1.5e5, 1e6], metavar="MPC",
                        help="distances of the sampler comparison (default 1e4 5e4 1.5e5 1e6)")
    parser.add_argument("--inclinations", type=float, nargs="+", default=[math.pi / 3, 0.4], metavar="RAD",
                        help="inclinations of the sampler comparison (default pi/3 0.4)")
    args = parser.parse_args()
    if args.part in ("reference", "all"):
        reference_part()
    if args.part in ("degeneracy", "all"):
        degeneracy_part()
    if args.part in ("sampler", "all"):
        sampler_part(args.steps, args.distances, args.inclinations)


if __name__ == "__main__":
    main()
