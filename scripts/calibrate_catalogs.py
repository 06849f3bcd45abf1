#!/usr/bin/env python
"""Fit the synthetic presets to the paper's population table (Table I) and max-SNR table (Table V).

Usage:  python scripts/calibrate_catalogs.py [--grid PATH] [--samples 400000] [--draws 4] [--write]
                                             [--check] [--no-fit] [--universes 1000] [--free ...]
                                             [--sample-cache DIR]

Refit on a new default grid (the whole sequence; times on 2 shared cores in catalogs/README.md):

    python scripts/calibrate_catalogs.py --grid grids/default.parquet --write   # fit; rewrites PRESET_TABLE,
                                                                                # CALIBRATION and the README
                                                                                # sentences
    memforecast synth-catalogs --out catalogs                                   # regenerate the files
    python scripts/calibrate_catalogs.py --grid grids/default.parquet --no-fit  # real forecast, 4 and 10 yr,
                                                                                # Table I and V side by side
    # then paste the printed tables into catalogs/README.md, docs/validation.md and README.md

The fit (catalogs/README.md, "The fit"):

1. **One fixed sample, SNRs drawn once.**  For each spin law (aligned tilts: short delays;
   isotropic: delays) ``--samples`` binaries are drawn from a broad proposal ``g``: ``z`` half
   log-uniform on [1e-3, 20], half uniform on (0, 20]; detector-frame ``log10 M`` uniform on the
   grid's [4, 8]; ``log10 q`` uniform on [0, 1]; spins from the preset law.  Each gets
   ``--draws`` extrinsic draws (``memforecast.population.universes.draw_extrinsic``, 4 years) and its
   SNRs from the grid through the forecast's own ``grid.prepare`` / ``grid.evaluate``;
   grid drops (status != 0: q > 10, |chi| > 0.99, masses outside) count as never detected,
   exactly as in the forecast.  Per binary ``f_k`` = fraction of its draws passing row k of
   ``ROWS``: the three counts (the thresholds of ``memforecast.population.stats``) and SNR_mem > x for
   each level x of Table V.
2. **Importance reweighting.**  For preset parameters theta the expected 4-year count of row
   k is ``mu_k = 4 rate mean_i[p_theta(x_i) / g(x_i) f_k(x_i)]`` with the preset's normalised
   density ``memforecast.population.catalogs.synthetic.log_density``: a smooth, deterministic function of
   theta (the sample never changes).  A universe is 4 distinct yearly files with fresh
   extrinsic draws: for the preset's own law (Poisson years, independent events) its count of
   events above x is Poisson(mu_x), so P(max SNR_mem > x) = 1 - exp(-mu_x) (``probabilities``).
3. **Objective** (minimised by scipy.optimize L-BFGS-B, jointly over all presets' parameters):
   ``sum_{preset, k} ((mu_k - m_k) / s_k)^2`` over Table I's columns, ``m_k`` the paper's median,
   ``s_k = max(0.05 m_k, 1/3)`` (a third of the acceptance window 15 % / 1 event; where the
   paper has 0 the target is ``mu = 0`` with ``s = ln(2) / 3``: a Poisson count has median 0
   for mu < ln 2);
   ``+ sum_{preset, x} ((P_x - P_paper,x) / (0.1 / 3))^2`` over Table V (a third of its 0.1 window);
   ``+ sum_{pairs, x} (max(0, |d_x| / 2 - sign(d_x) (P_short,x - P_delays,x)) / (0.1 / 3))^2``, a
   hinge keeping the paper's order of the short- and long-delay curves of the same seeds and
   SN (``ORDERED_PAIRS``; ``d_x`` the paper's difference, levels where it is 0 are free);
   ``+ sum_params ((theta - theta_0) / w)^2``, a weak Gaussian prior around the
   literature-motivated shapes (``PRIOR_CENTRE``, ``PRIOR_WIDTH``; the fit starts there), which
   keeps parameters the data do not constrain (e.g. the light SN presets' rate) where the
   Barausse models put them.  Analytic gradient throughout (``log_density_gradient``).
   The paper's 2-sigma widths are not fitted: for a Poisson preset they follow from the medians.
4. ``--write`` rewrites ``PRESET_TABLE`` and the record ``CALIBRATION`` (targets, grid
   checksum, free parameters, the fit's expectations) in ``src/memforecast/population/catalogs/synthetic.py``,
   and the calibration sentence of README.md and catalogs/README.md; then
   ``memforecast synth-catalogs --out catalogs``.
5. ``--check`` draws the presets' files as ``synth-catalogs`` does (temporary directory) and
   runs the real forecast (4 and 10 years, ``--universes``, seed 0), printing Table I and
   Table V side by side with the paper's (and the fit's 1 - exp(-mu_x)); ``--no-fit`` does
   only that, for the presets installed.
"""

import argparse
import math
import pprint
import re
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy import optimize

from memforecast.population import stats
from memforecast.population.catalogs import read_model
from memforecast.population.catalogs import synthetic
from memforecast.population.catalogs.synthetic import (COUNT_TOLERANCE, MAX_SNR_TOLERANCE,
                                                       PAPER_MAX_SNR_LEVELS, PAPER_MAX_SNR_TABLE,
                                                       PAPER_POPULATION_TABLE, PAPER_TABLE_YEARS,
                                                       ORDERED_PAIRS, PRESET_COLUMNS, PRESETS, log_density,
                                                       log_density_gradient, max_snr_order_violations as
                                                       order_violations, sample_tilt_cosine)
from memforecast.population.forecast import forecast_model
from memforecast.grid import load_grid
from memforecast.physics.params import distance_from_redshift
from memforecast.population.universes import draw_extrinsic, prepare_population

COLUMNS = ("n_detected", "n_snr_mem_gt_3", "n_snr_mem_gt_5")
#: Table V's levels x (the forecast's P(max SNR_mem > x) levels).
LEVELS = tuple(stats.MAX_SNR_LEVELS)
assert LEVELS == PAPER_MAX_SNR_LEVELS, "the forecast's max-SNR levels are not the paper's Table V levels"
#: Rows of a sample's fraction matrix ``f``: the three counts, then SNR_mem > x for each level.
ROWS = COLUMNS + tuple(f"snr_mem_gt_{x}" for x in LEVELS)
#: Scale of a Table V term: a third of the 0.1 window, as Table I's scales are a third of theirs.
P_SCALE = MAX_SNR_TOLERANCE / 3.0
#: Proposal support (the grid's detector-frame mass and mass-ratio ranges, z of the presets).
Z_MIN_LOG, Z_MAX = 1e-3, 20.0
LOG10_MASS_DET = (4.0, 8.0)
LOG10_Q_MAX = 1.0

#: Fitted per-preset parameters, their transform (fit coordinate) and bounds in the fit coordinate.
#: Bounds are wide physical ranges, not constraints: a fit ending on one is reported.
FITTED = {
    "rate_per_year": ("log", (math.log(0.05), math.log(5000.0))),
    "z_power": ("id", (0.0, 8.0)),
    "z_scale": ("log", (math.log(0.2), math.log(8.0))),
    "log10_mass_mean": ("id", (1.5, 8.0)),
    "log10_mass_sd": ("log", (math.log(0.1), math.log(1.5))),
    "log10_mass_z_slope": ("id", (-4.0, 4.0)),
    "q_power": ("id", (0.0, 4.0)),
}
#: Fitted per preset by default.  The mass-redshift slope and the q power were added for Table V: with
#: them at 0 and shared, the fit to Tables I and V stalls (catalogs/README.md, "Why the family was widened").
DEFAULT_FREE = ("rate_per_year", "z_power", "z_scale", "log10_mass_mean", "log10_mass_sd", "log10_mass_z_slope",
                "q_power")
#: Parameters of PRIOR_CENTRE's columns.
PRIOR_COLUMNS = ("rate_per_year", "z_power", "z_scale", "log10_mass_mean", "log10_mass_sd")
#: Fitted as one value for all presets unless named in ``--free`` (then one per preset).
SHARED = ("q_power",)
#: Prior centres (natural units): the hand-set shapes from the Barausse et al. (2020) / Barausse &
#: Lapi (2021) picture (catalogs/README.md, "The model") and the rates of the former detected-only
#: calibration.  Columns: rate [1/yr], a, z0, mu (z = 2), sigma; slope 0 and q power 1.5 for all.
PRIOR_CENTRE = {
    "light-short-sn": (60.0, 2.5, 2.0, 2.9, 0.3),
    "heavy-short-sn": (294.0, 2.0, 1.6, 5.7, 0.6),
    "light-delays-sn": (25.0, 1.5, 1.5, 3.0, 0.3),
    "heavy-delays-sn": (8.0, 1.5, 1.2, 6.0, 0.5),
    "light-short-nosn": (33.0, 2.5, 2.0, 4.0, 0.7),
    "heavy-short-nosn": (298.0, 2.0, 1.6, 5.7, 0.6),
    "light-delays-nosn": (10.0, 1.5, 1.5, 4.2, 0.7),
    "heavy-delays-nosn": (1.4, 1.5, 1.2, 6.0, 0.5),
}
PRIOR_SHARED = {"log10_mass_z_slope": 0.0, "q_power": 1.5}
#: Prior widths in the fit coordinate (log for rate, z0, sigma).
PRIOR_WIDTH = {"rate_per_year": math.log(10.0), "z_power": 1.5, "z_scale": 0.5, "log10_mass_mean": 0.5,
               "log10_mass_sd": 0.4, "log10_mass_z_slope": 1.0, "q_power": 0.75}


def prior_centre(model, parameter):
    """Prior centre of one parameter (natural units)."""
    if parameter in PRIOR_SHARED:
        return PRIOR_SHARED[parameter]
    return dict(zip(PRIOR_COLUMNS, PRIOR_CENTRE[model]))[parameter]


def forward(name, value):
    return math.log(value) if FITTED[name][0] == "log" else float(value)


def backward(name, x):
    return math.exp(x) if FITTED[name][0] == "log" else float(x)


# --- 1. the fixed sample ------------------------------------------------------------------

def proposal_log_density_z(z):
    """log g(z): half log-uniform on [Z_MIN_LOG, Z_MAX], half uniform on (0, Z_MAX]."""
    log_uniform = np.where(z >= Z_MIN_LOG, 0.5 / (z * math.log(Z_MAX / Z_MIN_LOG)), 0.0)
    return np.log(log_uniform + 0.5 / Z_MAX)


def draw_sample(grid, aligned, n, draws, seed, block=25000):
    """The fixed sample of one spin law: intrinsic parameters, log g and the column fractions f_k.

    Only binaries with some f_k > 0 are kept (the others add nothing to any count); ``n_total``
    is the number drawn, the denominator of every mean.
    """
    rng = np.random.default_rng(seed)
    spin = PRESETS["heavy-short-sn" if aligned else "heavy-delays-sn"]
    kept = {k: [] for k in ("z", "log10_mass", "q", "log_g", *ROWS)}
    for start in range(0, n, block):
        m = min(block, n - start)
        use_log = rng.random(m) < 0.5
        z = np.where(use_log, Z_MIN_LOG * (Z_MAX / Z_MIN_LOG) ** rng.random(m), Z_MAX * (1.0 - rng.random(m)))
        log10_mass_det = rng.uniform(*LOG10_MASS_DET, m)
        q = 10.0 ** rng.uniform(0.0, LOG10_Q_MAX, m)
        a1, a2 = (rng.uniform(0.0, spin.spin_max, m) for _ in range(2))
        c1, c2 = (sample_tilt_cosine(rng, m, aligned, spin.tilt_scale) for _ in range(2))
        prepared = grid.prepare(10.0 ** log10_mass_det, q, a1 * c1, a2 * c2, warn=False)
        inside = np.flatnonzero(prepared.status == 0)
        sub = type(prepared)(prepared.gram_ae[inside], prepared.gram_t[inside], prepared.status[inside])
        event = np.repeat(np.arange(inside.size), draws)
        distance = distance_from_redshift(z[inside])[event]
        snr_tot, snr_mem = grid.evaluate(sub, event, distance, **draw_extrinsic(rng, event.size, PAPER_TABLE_YEARS))
        f = {"n_detected": snr_tot > stats.DETECTION_SNR,
             "n_snr_mem_gt_3": snr_mem > stats.MEMORY_SNR_THRESHOLDS[0],
             "n_snr_mem_gt_5": snr_mem > stats.MEMORY_SNR_THRESHOLDS[1],
             **{f"snr_mem_gt_{x}": snr_mem > x for x in LEVELS}}
        f = {k: v.reshape(-1, draws).mean(axis=1) for k, v in f.items()}
        keep = (f["n_detected"] > 0) | (f["n_snr_mem_gt_3"] > 0)
        zi = z[inside][keep]
        kept["z"].append(zi)
        kept["log10_mass"].append(log10_mass_det[inside][keep] - np.log10(1.0 + zi))
        kept["q"].append(q[inside][keep])
        # g per unit (z, log10 M_src, q): dlog10 M_src = dlog10 M_det at fixed z; p(q) = p(log10 q) / (q ln 10)
        kept["log_g"].append(proposal_log_density_z(zi) - math.log(LOG10_MASS_DET[1] - LOG10_MASS_DET[0])
                             - math.log(LOG10_Q_MAX) - np.log(q[inside][keep] * math.log(10.0)))
        for k in ROWS:
            kept[k].append(f[k][keep])
        print(f"  sample ({'aligned' if aligned else 'isotropic'} spins): {start + m}/{n} drawn, "
              f"{sum(a.size for a in kept['z'])} kept", end="\r", flush=True)
    print()
    out = {k: np.concatenate(v) for k, v in kept.items()}
    out["f"] = np.stack([out.pop(k) for k in ROWS])
    out["n_total"] = n
    return out


# --- 2. expected counts by reweighting -------------------------------------------------------

def importance_weights(preset, sample):
    """``p_theta(x_i) / g(x_i)`` of the fixed sample's binaries."""
    return np.exp(log_density(preset, sample["z"], sample["log10_mass"], sample["q"]) - sample["log_g"])


def expected_counts(preset, sample, years=PAPER_TABLE_YEARS):
    """``mu_k``: expected number of events passing each column in ``years`` (module docstring, step 2)."""
    return years * preset.rate_per_year * (sample["f"] @ importance_weights(preset, sample)) / sample["n_total"]


def effective_sample_sizes(preset, sample):
    """Kish effective sample size of each column's weighted sum (how many binaries carry ``mu_k``)."""
    wf = importance_weights(preset, sample) * sample["f"]
    return wf.sum(axis=1) ** 2 / np.maximum((wf ** 2).sum(axis=1), 1e-300)


def target_and_scale(name):
    medians = np.array([PAPER_POPULATION_TABLE[name][k][0] for k in COLUMNS], dtype=float)
    scale = np.where(medians > 0, np.maximum(0.05 * medians, 1.0 / 3.0), math.log(2.0) / 3.0)
    return medians, scale


def paper_probabilities(name):
    """The paper's Table V row of ``name`` (fractions, one per level of :data:`LEVELS`)."""
    return np.array([PAPER_MAX_SNR_TABLE[name][x] for x in LEVELS])


def probabilities(mu):
    """P(max SNR_mem > x) of a universe from the expected counts above x: ``1 - exp(-mu_x)``.

    Exact for the preset's own law (Poisson years, independent events: the count above x is
    Poisson(mu_x)); the shipped files (100 years in five stratified 20-year blocks, multinomial
    years) are checked against it by ``--check``."""
    return -np.expm1(-np.asarray(mu))


def data_objective(mus):
    """The data part of the objective, term by term, and its derivatives by the expectations.

    Parameters
    ----------
    mus : dict
        ``{model: mu}``, ``mu`` the expected 4-year counts of :data:`ROWS`.

    Returns
    -------
    terms : dict
        ``{model: {"counts": chi2 (3,), "p_max": chi2 (levels,), "order": float}}``; ``"order"`` is
        charged to the short-delay model of an ordered pair.
    grad : dict
        ``{model: d(sum of all terms) / d mu}``.
    """
    terms, grad = {}, {}
    n = len(COLUMNS)
    for name, mu in mus.items():
        medians, scale = target_and_scale(name)
        r = (mu[:n] - medians) / scale
        rp = (probabilities(mu[n:]) - paper_probabilities(name)) / P_SCALE
        terms[name] = {"counts": r ** 2, "p_max": rp ** 2, "order": 0.0}
        grad[name] = np.concatenate([2.0 * r / scale, 2.0 * rp / P_SCALE * np.exp(-mu[n:])])
    for short, delayed in ORDERED_PAIRS:
        if short not in mus or delayed not in mus:
            continue
        paper = paper_probabilities(short) - paper_probabilities(delayed)
        sign = np.sign(paper)
        # a hinge: the fitted curves keep the paper's order with at least half its gap
        gap = probabilities(mus[short][n:]) - probabilities(mus[delayed][n:])
        h = np.where(sign != 0, np.maximum(0.0, 0.5 * np.abs(paper) - sign * gap), 0.0)
        terms[short]["order"] = float(((h / P_SCALE) ** 2).sum())
        g = 2.0 * h / P_SCALE ** 2 * sign
        grad[short][n:] -= g * np.exp(-mus[short][n:])
        grad[delayed][n:] += g * np.exp(-mus[delayed][n:])
    return terms, grad


# --- 3. the objective ---------------------------------------------------------------------------

class Fit:
    """Parameter vector <-> presets, and the objective (module docstring)."""

    def __init__(self, presets, samples, free):
        unknown = [p for p in free if p not in FITTED]
        if unknown:
            sys.exit(f"--free: unknown parameters {unknown}; choose from {list(FITTED)}")
        self.names = list(presets)
        self.start = presets
        self.samples = samples
        self.free = list(free)                 # per-preset names fitted
        self.shared = [p for p in SHARED if p not in free]
        self.slots = [(n, p) for n in self.names for p in self.free] + [(None, p) for p in self.shared]
        # the fit starts from the prior centres, so that a rerun reproduces the table it wrote
        self.prior_centre = np.array([forward(p, prior_centre(n, p)) for n, p in self.slots])
        self.x0 = self.prior_centre.copy()
        self.prior_width = np.array([PRIOR_WIDTH[p] for _, p in self.slots])
        self.bounds = [FITTED[p][1] for _, p in self.slots]
        self.n_evaluations = 0
        self._cache = None

    def presets(self, x):
        shared = {p: backward(p, v) for (n, p), v in zip(self.slots, x) if n is None}
        out = {}
        for name in self.names:
            values = {p: backward(p, v) for (n, p), v in zip(self.slots, x) if n == name}
            out[name] = replace(self.start[name], **values, **shared)
        return out

    def expectations(self, preset, gradient=False):
        """Expected 4-year counts of :data:`ROWS` and (with ``gradient``) ``{parameter: d mu / d parameter}``."""
        sample = self.samples[preset.aligned_spins]
        w = importance_weights(preset, sample)
        c = PAPER_TABLE_YEARS * preset.rate_per_year / sample["n_total"]
        mu = c * (sample["f"] @ w)
        if not gradient:
            return mu
        derivatives = {"rate_per_year": mu / preset.rate_per_year}
        fw = sample["f"] * w
        for name, d_log_p in log_density_gradient(preset, sample["z"], sample["log10_mass"], sample["q"]).items():
            derivatives[name] = c * (fw @ d_log_p)
        return mu, derivatives

    def data_terms(self, presets):
        return data_objective({name: self.expectations(p) for name, p in presets.items()})[0]

    def prior_term(self, x):
        return float((((x - self.prior_centre) / self.prior_width) ** 2).sum())

    def __call__(self, x):
        """Objective and its analytic gradient (chain rule through the fit coordinates)."""
        if self._cache is not None and np.array_equal(self._cache[0], x):
            return self._cache[1]
        self.n_evaluations += 1
        presets = self.presets(x)
        value = self.prior_term(x)
        grad = 2.0 * (x - self.prior_centre) / self.prior_width ** 2
        mus, dmus = {}, {}
        for name, preset in presets.items():
            mus[name], dmus[name] = self.expectations(preset, gradient=True)
        terms, dvalue = data_objective(mus)
        value += sum(t["counts"].sum() + t["p_max"].sum() + t["order"] for t in terms.values())
        for i, (name, p) in enumerate(self.slots):
            jacobian = backward(p, x[i]) if FITTED[p][0] == "log" else 1.0
            owners = [name] if name is not None else self.names
            grad[i] += jacobian * sum(dvalue[n] @ dmus[n][p] for n in owners)
        self._cache = (x.copy(), (value, grad))
        return value, grad


def fit(presets, samples, free, maxiter):
    problem = Fit(presets, samples, free)
    history = []

    def report(xk):
        history.append(problem(xk)[0])
        if len(history) % 25 == 0:
            terms = problem.data_terms(problem.presets(xk))
            worst = sorted(terms, key=lambda n: -(terms[n]["counts"].sum() + terms[n]["p_max"].sum()
                                                  + terms[n]["order"]))[:3]
            print(f"  iteration {len(history):3d}: objective {history[-1]:.6g}; largest data terms: "
                  + ", ".join(f"{n} {terms[n]['counts'].sum():.2f}+{terms[n]['p_max'].sum():.2f}"
                              f"+{terms[n]['order']:.2f}" for n in worst), flush=True)

    print(f"start: objective {problem(problem.x0)[0]:.6g} ({len(problem.x0)} parameters)")
    result = optimize.minimize(problem, problem.x0, jac=True, method="L-BFGS-B", bounds=problem.bounds,
                               callback=report, options={"maxiter": maxiter, "ftol": 1e-6, "gtol": 1e-5})
    return problem, result


# --- 4. writing the table and the calibration record -------------------------------------------

def rounded(presets):
    """``presets`` with their numbers rounded as :func:`format_row` writes them."""
    return {name: replace(p, **{c: float(f"{getattr(p, c):.6g}") for c in PRESET_COLUMNS
                                if not isinstance(getattr(p, c), (str, bool))})
            for name, p in presets.items()}


def format_row(preset):
    values = []
    for column in PRESET_COLUMNS:
        v = getattr(preset, column)
        values.append(repr(v) if isinstance(v, (str, bool)) else f"{v:.6g}")
    return "    (" + ", ".join(values) + "),"


def _rewrite_block(text, marker, block, path):
    new, n = re.subn(rf"(# BEGIN {marker}\n).*?(# END {marker})", lambda m: m.group(1) + block + m.group(2),
                     text, flags=re.S)
    if n != 1:
        sys.exit(f"{path}: no '# BEGIN/END {marker}' block to rewrite")
    return new


def write_table(presets, record, path=Path(synthetic.__file__)):
    """Rewrite ``PRESET_TABLE`` and ``CALIBRATION`` in synthetic.py (between their BEGIN/END markers)."""
    text = path.read_text()
    block = "PRESET_TABLE = (\n" + "\n".join(format_row(p) for p in presets.values()) + "\n)\n"
    text = _rewrite_block(text, "FITTED PRESET TABLE", block, path)
    text = _rewrite_block(text, "CALIBRATION RECORD", "CALIBRATION = " + pprint.pformat(record, width=110,
                                                                                     sort_dicts=False) + "\n",
                          path)
    path.write_text(text)
    print(f"wrote the fitted table and its calibration record into {path}")
    write_sentence(synthetic.calibration_sentence(record))


#: Pages whose sentence on what the presets are fitted to is rewritten from the record by ``--write``.
SENTENCE_PAGES = ("README.md", "catalogs/README.md")


def write_sentence(sentence, root=Path(__file__).resolve().parents[1]):
    """Put the calibration sentence between the ``<!-- BEGIN/END CALIBRATION SENTENCE -->`` markers of
    :data:`SENTENCE_PAGES`."""
    for page in SENTENCE_PAGES:
        path = root / page
        text, n = re.subn(r"(<!-- BEGIN CALIBRATION SENTENCE -->).*?(<!-- END CALIBRATION SENTENCE -->)",
                          lambda m: m.group(1) + sentence + m.group(2), path.read_text(), flags=re.S)
        if n != 1:
            sys.exit(f"{path}: no '<!-- BEGIN/END CALIBRATION SENTENCE -->' markers to rewrite")
        path.write_text(text)
        print(f"wrote the calibration sentence into {path}")


def calibration_record(problem, result, presets, grid, args, seconds):
    """The record ``synthetic.CALIBRATION``: what the fit was fitted to, on which grid, how, and what it expects."""
    expected = {}
    for name, preset in presets.items():
        mu = problem.expectations(preset)
        p = probabilities(mu[len(COLUMNS):])
        expected[name] = {**{k: float(f"{m:.4g}") for k, m in zip(COLUMNS, mu)},
                          **{f"p_max_snr_mem_gt_{x}": float(f"{v:.4g}") for x, v in zip(LEVELS, p)}}
    data = sum(t["counts"].sum() + t["p_max"].sum() + t["order"] for t in problem.data_terms(presets).values())
    return {
        "targets": list(synthetic.CALIBRATION_TARGETS),
        "grid": grid.checksum[:12],
        "free": list(problem.free),
        "shared": list(problem.shared),
        "samples": args.samples, "draws": args.draws, "sample_seed": args.sample_seed,
        "objective": float(f"{result.fun:.5g}"), "data_part": float(f"{data:.5g}"),
        "iterations": int(result.nit), "seconds": round(seconds),
        "expected": expected,
    }


# --- 5. the real forecast --------------------------------------------------------------------

def check(presets, grid, universes, years_list=(4, 10)):
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for preset in presets.values():
            synthetic.write_preset(preset, tmp)
            population = prepare_population(read_model(f"{tmp}/{preset.name}"), grid)
            for years in years_list:
                result = forecast_model(population, grid, years, universes, seed=0)
                rows.append((preset, years, result))
    return rows


def _count_within(ours, median):
    fraction, events = COUNT_TOLERANCE
    return abs(ours - median) <= max(fraction * median, events)


def print_check(rows, expected=None):
    """The side-by-side tables of catalogs/README.md (Table I, Table V, the other outputs); returns the misses.

    ``expected`` (``{model: {key: value}}``, the fit's own expectations) adds the fit's
    1 - exp(-mu_x) beside the real forecast's P(max SNR_mem > x)."""
    print("\nTable I (4 yr) and the 10-year counts: ours, median (2.5-97.5 %) / paper, median (+2 sigma -2 sigma)\n")
    print("| model | T [yr] | detected: ours (2.5-97.5 %) | paper | SNR_mem > 3: ours | paper "
          "| SNR_mem > 5: ours | paper | dropped |")
    print("|---|---|---|---|---|---|---|---|---|")
    failures = []
    for preset, years, result in rows:
        s = result.summary
        cells = []
        for k in COLUMNS:
            ours = f"{s[k + '_median']:g} ({round(s[k + '_lo'], 1):g}-{round(s[k + '_hi'], 1):g})"
            if years == PAPER_TABLE_YEARS:
                m, hi, lo = PAPER_POPULATION_TABLE[preset.name][k]
                paper = f"{m} (+{hi} -{lo})" if m else "0"
                if not _count_within(s[k + "_median"], m):
                    failures.append((preset.name, k, s[k + "_median"], m))
            else:
                paper = "-"
            cells += [ours, paper]
        print(f"| {preset.name} | {years} | " + " | ".join(cells)
              + f" | {100 * result.population.dropped_fraction:.1f} % |")
    print("\nTable V (4 yr): P(max SNR_mem > x), ours / paper"
          + ("; [the fit's 1 - exp(-mu_x)]" if expected else "") + "\n")
    print("| model | " + " | ".join(str(x) for x in LEVELS) + " |")
    print("|---|" + "---|" * len(LEVELS))
    ours_p = {}
    for preset, years, result in rows:
        if years != PAPER_TABLE_YEARS:
            continue
        s = result.summary
        ours_p[preset.name] = {x: s[f"p_max_snr_mem_gt_{x}"] for x in LEVELS}
        cells = []
        for x in LEVELS:
            ours, paper = ours_p[preset.name][x], PAPER_MAX_SNR_TABLE[preset.name][x]
            bold = abs(ours - paper) > MAX_SNR_TOLERANCE
            if bold:
                failures.append((preset.name, f"p_max_snr_mem_gt_{x}", ours, paper))
            cell = f"{ours:.3g} / {paper:.3g}"
            if expected:
                cell += f" [{expected[preset.name][f'p_max_snr_mem_gt_{x}']:.3g}]"
            cells.append(f"**{cell}**" if bold else cell)
        print(f"| {preset.name} | " + " | ".join(cells) + " |")
    if len(ours_p) == len(PAPER_MAX_SNR_TABLE):
        violations = order_violations(ours_p)
        failures += [("order", *v) for v in violations]
        print("\nthe paper's order of the short- and long-delay curves holds at every x" if not violations else
              f"\norder inverted: {violations}")
    print("\nThe other outputs, as they come out: events for cumulative log10 B > 2, and P(max SNR_mem > x)\n")
    print("| model | T [yr] | events for cumulative log10 B > 2: median (2.5-97.5 %) | never | "
          + " | ".join(f"P(max SNR_mem > {x})" for x in stats.MAX_SNR_LEVELS) + " |")
    print("|---|---|---|---|" + "---|" * len(stats.MAX_SNR_LEVELS))
    for preset, years, result in rows:
        s = result.summary
        bf = f"{s['bf_events_median']:.3g} ({s['bf_events_lo']:.3g}-{s['bf_events_hi']:.3g})"
        print(f"| {preset.name} | {years} | {bf} | {100 * s['bf_never_fraction']:.1f} % | "
              + " | ".join(f"{s[f'p_max_snr_mem_gt_{x}']:.3f}" for x in stats.MAX_SNR_LEVELS) + " |")
    return failures


def cached_samples(grid, args):
    """The fixed samples of both spin laws, kept in ``--sample-cache`` keyed by grid checksum and options."""
    key = f"{grid.checksum[:16]}-{args.samples}-{args.draws}-{args.sample_seed}-{len(ROWS)}"
    path = Path(args.sample_cache) / f"calibration-sample-{key}.npz" if args.sample_cache else None
    if path is not None and path.is_file():
        with np.load(path) as data:
            samples = {aligned: {k.split("/", 1)[1]: data[k] for k in data.files if k.startswith(f"{int(aligned)}/")}
                       for aligned in (True, False)}
        for s in samples.values():
            s["n_total"] = int(s["n_total"])
        print(f"fixed sample read from {path}")
        return samples
    samples = {aligned: draw_sample(grid, aligned, args.samples, args.draws, args.sample_seed + aligned)
               for aligned in (True, False)}
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, **{f"{int(a)}/{k}": v for a, s in samples.items() for k, v in s.items()})
        print(f"fixed sample saved to {path}")
    return samples


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default=None, help="SNR grid file (default: the shipped one)")
    parser.add_argument("--samples", type=int, default=400000, help="proposal binaries per spin law")
    parser.add_argument("--draws", type=int, default=4, help="extrinsic draws per proposal binary")
    parser.add_argument("--sample-seed", type=int, default=1, help="seed of the fixed sample")
    parser.add_argument("--sample-cache", default=None, metavar="DIR",
                        help="keep the fixed sample in DIR (keyed by the grid's checksum) for reruns")
    parser.add_argument("--maxiter", type=int, default=1000)
    parser.add_argument("--free", default=",".join(DEFAULT_FREE),
                        help=f"per-preset parameters fitted (comma list, from {list(FITTED)}); "
                             f"{list(SHARED)} not named here are fitted as one value for all presets")
    parser.add_argument("--write", action="store_true", help="rewrite PRESET_TABLE and CALIBRATION in synthetic.py")
    parser.add_argument("--check", action="store_true", help="run the real forecast of the fitted presets")
    parser.add_argument("--no-fit", action="store_true", help="only --check the current presets")
    parser.add_argument("--universes", type=int, default=1000)
    args = parser.parse_args()
    grid = load_grid(args.grid)
    print(f"grid {args.grid or 'default'}: checksum {grid.checksum[:12]}")
    presets = dict(PRESETS)
    expected = synthetic.CALIBRATION.get("expected") if args.no_fit else None
    if not args.no_fit:
        t0 = time.perf_counter()
        samples = cached_samples(grid, args)
        t1 = time.perf_counter()
        print(f"fixed sample: {t1 - t0:.0f} s, kept {samples[True]['z'].size} (aligned) and "
              f"{samples[False]['z'].size} (isotropic) of {args.samples} each")
        problem, result = fit(presets, samples, [p for p in args.free.split(",") if p], args.maxiter)
        t2 = time.perf_counter()
        # as written into PRESET_TABLE (6 significant digits), so that the record and --check are the shipped presets'
        presets = rounded(problem.presets(result.x))
        terms = problem.data_terms(presets)
        data = sum(t["counts"].sum() + t["p_max"].sum() + t["order"] for t in terms.values())
        print(f"\nL-BFGS-B: {result.message} after {result.nit} iterations, {problem.n_evaluations} "
              f"evaluations, {t2 - t1:.0f} s; final objective {result.fun:.5g} (data {data:.4g})")
        for (name, p), x, (lo, hi) in zip(problem.slots, result.x, problem.bounds):
            if min(x - lo, hi - x) < 1e-3 * (hi - lo):
                print(f"  ON A BOUND: {name or 'shared'} {p} = {backward(p, x):.4g}")
        print("\n| model | rate [1/yr] | a | z0 | mu (z=2) | sigma | slope | b | mu_det, mu_3, mu_5 (4 yr) | "
              "paper | chi2: counts, P(max), order | ESS (det, 3, 5, x=60) |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for name, preset in presets.items():
            sample = samples[preset.aligned_spins]
            mu = problem.expectations(preset)
            ess = effective_sample_sizes(preset, sample)
            medians, _ = target_and_scale(name)
            t = terms[name]
            print(f"| {name} | {preset.rate_per_year:.4g} | {preset.z_power:.3g} | {preset.z_scale:.3g} | "
                  f"{preset.log10_mass_mean:.3g} | {preset.log10_mass_sd:.3g} | {preset.log10_mass_z_slope:.3g} | "
                  f"{preset.q_power:.3g} | " + ", ".join(f"{m:.3g}" for m in mu[:len(COLUMNS)]) + " | "
                  + ", ".join(f"{m:g}" for m in medians)
                  + f" | {t['counts'].sum():.3g}, {t['p_max'].sum():.3g}, {t['order']:.3g} | "
                  + ", ".join(f"{e:.0f}" for e in (*ess[:len(COLUMNS)], ess[-1])) + " |")
        record = calibration_record(problem, result, presets, grid, args, t2 - t0)
        expected = record["expected"]
        print("\nfit's P(max SNR_mem > x) = 1 - exp(-mu_x) / paper:")
        for name in presets:
            print(f"  {name}: " + "  ".join(f"{expected[name][f'p_max_snr_mem_gt_{x}']:.3f}/"
                                          f"{PAPER_MAX_SNR_TABLE[name][x]:.3f}" for x in LEVELS))
        violations = order_violations({n: {x: expected[n][f"p_max_snr_mem_gt_{x}"] for x in LEVELS} for n in presets})
        print("order kept at the fit's expectation" if not violations else f"ORDER INVERTED: {violations}")
        if args.write:
            write_table(presets, record)
    if args.check or args.no_fit:
        t3 = time.perf_counter()
        failures = print_check(check(presets, grid, args.universes), expected)
        print(f"\nreal forecast: {time.perf_counter() - t3:.0f} s")
        print("\nevery Table I median within 15 % or 1 event, every Table V probability within 0.1, order kept"
              if not failures else f"\noutside the windows: {failures}")


if __name__ == "__main__":
    main()
