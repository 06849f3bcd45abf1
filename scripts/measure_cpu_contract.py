"""Measure the reproducibility contract (docs/reproducibility.md §3): native CPU against an emulated
generic x86-64-v3 target (memforecast.runtime.provenance.generic_x86_64_v3_environment).

    python scripts/measure_cpu_contract.py [--years 4 10] [--universes 1000] [--seed 0] [--work DIR]

Runs itself twice in fresh processes, natively and under the emulated target; each run
(``--dump DIR``) writes

- the SNR_tot and SNR_mem of every draw of the forecast of all shipped presets (the same draws
  ``memforecast forecast --years ...`` evaluates: ``universes.simulate``, through ``SNRGrid``'s
  lookups);
- the forecast's per-universe values (``run_forecasts``: counts, N_det for log10 B > 2, maxima);
- the eight presets regenerated (``synthetic.write_preset``, ``synthetic.DEFAULT_YEARS`` = 100 files each) and the per-universe
  values of the same forecast on them.

Then it prints: the largest relative difference of SNR_tot and SNR_mem per draw, how many draws
cross a cut (8 for SNR_tot; 3, 5 and the precision cuts for SNR_mem) on one target and not the
other, how many universes' values differ, the regenerated presets' largest relative difference
against the shipped files, and whether the forecast on them gives the shipped files' counts.
On a CPU without AVX-512 the two runs differ only in numba's target (numpy runs its AVX2 path in both).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

def dump(out, years_list, n_universes, seed):
    from memforecast.population.catalogs import load_models, synthetic
    from memforecast.population.catalogs.synthetic import PRESETS
    from memforecast.population.forecast import run_forecasts
    from memforecast.grid import load_grid
    from memforecast.runtime.provenance import platform_fingerprint
    from memforecast.population.universes import prepare_population, simulate

    os.makedirs(out, exist_ok=True)
    grid = load_grid()
    models = load_models()
    with open(os.path.join(out, "platform.json"), "w") as handle:
        json.dump(platform_fingerprint(), handle, indent=1)
    for model in models:
        population = prepare_population(model, grid)
        for years in years_list:
            tot, mem = [], []
            for batch in simulate(population, grid, years, n_universes, seed):
                tot.append(batch.snr_tot)
                mem.append(batch.snr_mem)
            np.savez(os.path.join(out, f"snr_{model.name}_{years}.npz"), tot=np.concatenate(tot),
                     mem=np.concatenate(mem))
    catalogs = os.path.join(out, "catalogs")
    for preset in PRESETS.values():
        synthetic.write_preset(preset, catalogs)
    for tag, chosen in (("shipped", models), ("regenerated", load_models(catalogs))):
        run = run_forecasts(chosen, grid, tuple(years_list), n_universes, seed=seed)
        np.savez(os.path.join(out, f"universes_{tag}.npz"),
                 **{f"{r.model.name}|{r.years}|{k}": np.asarray(v) for r in run.results
                    for k, v in r.per_universe.items()})


def relative_difference(a, b):
    finite = np.isfinite(a) & np.isfinite(b) & (b != 0)
    return np.abs(a[finite] / b[finite] - 1.0)


def compare(native, generic, years_list):
    from memforecast.population.catalogs.parquet import PARQUET_COLUMNS, read_parquet_columns
    from memforecast.population.catalogs.synthetic import PRESETS, year_file_name
    from memforecast.runtime.resources import default_catalog_root
    from memforecast.population.stats import STATISTICS

    for tag, path in (("native", native), ("generic", generic)):
        p = json.load(open(os.path.join(path, "platform.json")))
        print(f"{tag}: {p['cpu_model']}, numpy {p['numpy_simd']}, numba {p['numba_target']['cpu_name']} "
              f"(avx512f {p['numba_target']['avx512f']})")
    cuts = {"tot": (), "mem": ()}   # every count's cut (memforecast.population.stats.STATISTICS)
    for count in STATISTICS.counts:
        cuts[count.quantity.removeprefix("snr_")] += (float(count.threshold),)
    worst = {"tot": 0.0, "mem": 0.0}
    n_draws = 0
    flips = {(k, c): 0 for k in cuts for c in cuts[k]}
    differ = {"tot": 0, "mem": 0}
    nan_mismatch = 0
    all_rel = {"tot": [], "mem": []}
    for name in sorted(PRESETS):
        for years in years_list:
            a = np.load(os.path.join(native, f"snr_{name}_{years}.npz"))
            b = np.load(os.path.join(generic, f"snr_{name}_{years}.npz"))
            n_draws += a["tot"].size
            for k in ("tot", "mem"):
                nan_mismatch += int(np.sum(np.isnan(a[k]) != np.isnan(b[k])))
                rel = relative_difference(b[k], a[k])
                differ[k] += int(np.sum(rel > 0))
                all_rel[k].append(rel)
                worst[k] = max(worst[k], float(rel.max(initial=0.0)))
                for c in cuts[k]:
                    flips[(k, c)] += int(np.sum((a[k] > c) != (b[k] > c)))
    print(f"\nSNR lookups: {n_draws} draws ({len(PRESETS)} presets, {' + '.join(map(str, years_list))} years); "
          f"NaN patterns differ in {nan_mismatch}")
    for k in ("tot", "mem"):
        rel = np.concatenate(all_rel[k])
        print(f"  SNR_{k}: {differ[k]} draws differ ({differ[k] / max(rel.size, 1):.1%}); max relative difference "
              f"{worst[k]:.2e}, 99.9th percentile {np.quantile(rel, 0.999):.2e}, median {np.median(rel):.1e}")
    for (k, c), n in flips.items():
        print(f"  draws with SNR_{k} > {c:.4g} on one target only: {n}")
    for tag in ("shipped", "regenerated"):
        a = np.load(os.path.join(native, f"universes_{tag}.npz"))
        b = np.load(os.path.join(generic, f"universes_{tag}.npz"))
        changed = [k for k in a.files if not np.array_equal(a[k], b[k], equal_nan=True)]
        counts = [k for k in changed if "|n_" in k or "|bf_" in k]
        print(f"\nper-universe values, forecast on the {tag} presets: {len(a.files)} columns, "
              f"{len(changed)} differ native vs generic, of them counts: {counts or 'none'}")
        for k in changed:
            x, y = a[k].astype(float), b[k].astype(float)
            print(f"  {k}: {int(np.sum(~np.isclose(x, y, rtol=0, atol=0, equal_nan=True)))} universes, "
                  f"max relative {np.nanmax(relative_difference(y, x), initial=0.0):.2e}")
    shipped = np.load(os.path.join(native, "universes_shipped.npz"))
    for tag, path in (("native", native), ("generic", generic)):
        regenerated = np.load(os.path.join(path, "universes_regenerated.npz"))
        changed = [k for k in shipped.files if ("|n_" in k or "|bf_" in k)
                   and not np.array_equal(shipped[k], regenerated[k], equal_nan=True)]
        print(f"counts of the forecast on the presets regenerated by the {tag} run vs the shipped files "
              f"(native): {'identical' if not changed else 'differ: ' + ', '.join(changed)}")
    print(f"\npresets regenerated ({synthetic.DEFAULT_YEARS} files each) against the shipped files:")
    root = default_catalog_root()
    for tag, path in (("native", native), ("generic", generic)):
        worst_c, n_diff, n_all = 0.0, 0, 0
        for name in sorted(PRESETS):
            for year in range(synthetic.DEFAULT_YEARS):
                fresh, _ = read_parquet_columns(os.path.join(path, "catalogs", name, year_file_name(year)))
                ship, _ = read_parquet_columns(os.path.join(root, name, year_file_name(year)))
                for column in PARQUET_COLUMNS:
                    n_all += ship[column].size
                    n_diff += int(np.sum(fresh[column] != ship[column]))
                    scale = np.maximum(np.abs(ship[column]), 1e-300)
                    worst_c = max(worst_c, float(np.max(np.abs(fresh[column] - ship[column]) / scale, initial=0.0)))
        print(f"  {tag}: {n_diff} of {n_all} values differ, max relative difference {worst_c:.2e}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--years", type=int, nargs="+", default=[4, 10])
    parser.add_argument("--universes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--work", help="directory for the two runs' files (default: a temporary one)")
    parser.add_argument("--dump", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.dump:
        dump(args.dump, args.years, args.universes, args.seed)
        return 0
    from memforecast.runtime.provenance import CPU_ENVIRONMENT, generic_x86_64_v3_environment

    work = args.work or tempfile.mkdtemp(prefix="cpu-contract-")
    env, reason = generic_x86_64_v3_environment(os.path.join(work, "numba-cache-x86-64-v3"))
    if env is None:
        print(f"nothing to compare: {reason}")
        return 0
    print(reason)
    base = {k: v for k, v in os.environ.items() if k not in CPU_ENVIRONMENT + ("NUMBA_CACHE_DIR",)}
    common = ["--years", *map(str, args.years), "--universes", str(args.universes), "--seed", str(args.seed)]
    for tag, extra in (("native", {}), ("generic", env)):
        subprocess.run([sys.executable, os.path.abspath(__file__), "--dump", os.path.join(work, tag), *common],
                       check=True, env=dict(base, **extra))
    compare(os.path.join(work, "native"), os.path.join(work, "generic"), args.years)
    print(f"\n(files in {work})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
