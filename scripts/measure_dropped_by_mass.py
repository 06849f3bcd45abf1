"""Direct SNRs of the preset events that the default grid drops for their mass (issue 32 item 5, first look).

The default grid covers detector-frame total masses 1e4..1e8 Msun; a forecast drops (and counts) the
events outside. This script draws a sample of those events per preset (q <= 10 and |chi| <= 0.99, so
that mass is the only reason), gives each one random orientation (isotropic sky and inclination,
uniform phase, psi, t_c over 4 years; one seeded stream) and computes its SNRs directly
(``memforecast.compute_snr``, SEOBNRv5HM, the grid's settings) with the band's upper edge at 0.1 Hz
(today's) and 1 Hz (LISA's). It prints, per preset, how many sampled events would be detected
(SNR_tot > 8), have SNR_mem > 3, or be orphan memories (SNR_mem > 3 with SNR_osc < 8).

    python scripts/measure_dropped_by_mass.py --per-preset 150 [--presets light-short-sn,heavy-short-sn]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import memforecast as mf
from memforecast.physics.params import distance_from_redshift_table
from memforecast.population.catalogs.model import read_model

YEAR_S = 365.25 * 86400.0
PRESETS = ("light-short-sn", "light-delays-sn", "light-short-nosn", "light-delays-nosn", "heavy-short-sn",
           "heavy-short-nosn", "heavy-delays-sn", "heavy-delays-nosn")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--catalogs", default="catalogs", help="the presets' directory (default catalogs/)")
    parser.add_argument("--presets", default=",".join(PRESETS))
    parser.add_argument("--per-preset", type=int, default=150, help="events sampled per preset (default 150)")
    parser.add_argument("--seed", type=int, default=20261225)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    for name in args.presets.split(","):
        model = read_model(f"{args.catalogs}/{name}")
        z, m1, m2, c1, c2 = (np.concatenate([getattr(c, k) for c in model.years]) for k in ("z", "m1", "m2", "chi1z", "chi2z"))
        mass, q = (m1 + m2) * (1.0 + z), m1 / m2
        dropped = np.flatnonzero(((mass < 1e4) | (mass > 1e8)) & (q <= 10) & (np.abs(c1) <= 0.99) & (np.abs(c2) <= 0.99))
        sample = rng.choice(dropped, size=min(args.per_preset, dropped.size), replace=False)
        counts = {f: {"detected": 0, "mem3": 0, "orphan": 0, "max_mem": 0.0} for f in (0.1, 1.0)}
        start = time.time()
        for i in sample:
            distance = float(distance_from_redshift_table(np.array([z[i]]))[0])
            angles = dict(inclination=math.acos(rng.uniform(-1, 1)), phase=rng.uniform(0, 2 * math.pi),
                          psi=rng.uniform(0, math.pi), ecliptic_longitude=rng.uniform(0, 2 * math.pi),
                          ecliptic_latitude=math.asin(rng.uniform(-1, 1)), t_c=rng.uniform(0, 4 * YEAR_S))
            for f_max, c in counts.items():
                r = mf.compute_snr(float(mass[i]), float(q[i]), float(c1[i]), float(c2[i]), distance_mpc=distance,
                                   f_max_hz=f_max, **angles)
                c["detected"] += r.snr_tot > 8
                c["mem3"] += r.snr_mem > 3
                c["orphan"] += r.snr_mem > 3 and r.snr_osc < 8
                c["max_mem"] = max(c["max_mem"], r.snr_mem)
        low = int((mass[dropped] < 1e4).sum())
        print(f"{name}: {dropped.size} events dropped for their mass ({low} below 1e4, {dropped.size - low} above 1e8 Msun; "
              f"{dropped.size / model.n_files:.2f} per 1-year file); {sample.size} sampled in {time.time() - start:.0f} s")
        for f_max, c in counts.items():
            print(f"  f_max {f_max:g} Hz: SNR_tot > 8: {c['detected']}, SNR_mem > 3: {c['mem3']}, orphans: {c['orphan']}, "
                  f"largest SNR_mem {c['max_mem']:.3g}")


if __name__ == "__main__":
    main()
