"""Forecast statistics: threshold counts, P(max SNR_mem > x), cumulative Bayes factors.

Per universe (:func:`summarise_batch`), the statistics of the table :data:`STATISTICS`:

* counts of events with ``SNR_tot > 8`` (detected), ``SNR_mem > 3``, ``SNR_mem > 5`` and orphan memories;
* the largest SNR_mem;
* counts of events whose SNR_mem reaches an amplitude precision ``delta_gamma`` of 25, 10
  and 5 %, with ``delta_gamma = 2.5 SNR_mem^-1.1`` (paper Sec. IV D; its rounded law);
* the cumulative Bayes factor (paper Sec. V): the detected events are put in random order
  :data:`N_ORDERINGS` times; in each ordering the number of events needed for
  ``sum log10 B_i > 2`` is counted; the universe's value is the mean over orderings, +inf
  when an ordering never gets there.

``log10 B_i`` follows one of the dispersion models of :mod:`memforecast.physics.dispersion`
(``mean``, ``gaussian``, ``paper``; docs/physics.md §9).

One draw per event per universe, shared by all orderings.  Over universes
(:func:`summarise`): median and 2.5 / 97.5 % quantiles (the paper's "median ±2 sigma")
and the fraction of universes with an event above each SNR_mem level, with its binomial
standard error.

:data:`STATISTICS` is the one place the statistics are defined: each with its key (the
column name), a plain title, a LaTeX title and how it is computed.  The counter and every
table and figure writer iterate over it, so changing a threshold there changes every output
consistently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..errors import InputError
from ..physics.dispersion import BAYES_FACTOR_TARGET, DISPERSION_MODELS, dispersion_model
from .universes import OSC_MEMORY_SNR

#: Detection threshold on SNR_tot (paper Sec. V).
DETECTION_SNR = 8.0
#: SNR_mem thresholds counted per universe.
MEMORY_SNR_THRESHOLDS = (3.0, 5.0)
#: Levels x of P(max SNR_mem > x).
MAX_SNR_LEVELS = (5, 10, 15, 20, 25, 30, 40, 50, 60)
#: Random orderings of the detected events per universe.
N_ORDERINGS = 500
#: Amplitude precisions counted per universe.
PRECISION_LEVELS = (0.25, 0.10, 0.05)
#: ``delta_gamma = A SNR_mem^-p`` (paper Sec. IV D, rounded law).
PRECISION_AMPLITUDE = 2.5
PRECISION_EXPONENT = 1.1
#: Names of the dispersion models of log10 B (the ``--bf-noise`` choices).
BF_NOISE_MODELS = tuple(DISPERSION_MODELS)
#: An orphan memory: SNR_mem above the first with the oscillatory-only SNR_osc below the second (issue 32).
ORPHAN_SNR = (OSC_MEMORY_SNR, 8.0)
#: Quantiles reported over universes (median and the paper's "±2 sigma").
QUANTILES = (0.5, 0.025, 0.975)


def amplitude_precision(snr_mem):
    """Fractional precision of the memory amplitude, ``delta_gamma = 2.5 SNR_mem^-1.1`` (paper Sec. IV D)."""
    return PRECISION_AMPLITUDE * np.asarray(snr_mem, dtype=float) ** -PRECISION_EXPONENT


def snr_for_precision(delta_gamma):
    """SNR_mem at which :func:`amplitude_precision` equals ``delta_gamma``."""
    return (PRECISION_AMPLITUDE / np.asarray(delta_gamma, dtype=float)) ** (1.0 / PRECISION_EXPONENT)


# --- the statistics: one declarative table ---------------------------------------------------


@dataclass(frozen=True)
class Count:
    """A per-universe count: the events whose ``quantity`` exceeds ``threshold``.

    Attributes
    ----------
    key : str
        Column name of the per-universe value (and prefix of its ``_median, _lo, _hi``).
    title, latex : str
        Plain-text and LaTeX column titles.
    quantity : {"snr_tot", "snr_mem"}
        The draw attribute the cut applies to.
    threshold : float
    inclusive : bool
        Count ``quantity >= threshold`` instead of ``quantity > threshold``.
    below : tuple of (str, float)
        And ``other < value`` for each pair (orphans: ``("snr_osc", 8.0)``, NaN where a forecast skips it).
    """

    key: str
    title: str
    latex: str
    quantity: str
    threshold: float
    inclusive: bool = False
    below: tuple = ()

    def mask(self, draws):
        """Which draws (a :class:`memforecast.population.universes.UniverseBatch` or anything with them) pass."""
        values = getattr(draws, self.quantity)
        passed = values >= self.threshold if self.inclusive else values > self.threshold
        for other, value in self.below:
            passed = passed & (getattr(draws, other) < value)
        return passed


@dataclass(frozen=True)
class BayesFactorEvents:
    """Per universe: the detected events needed for the cumulative ``sum log10 B_i > target``.

    The mean over random orderings (:func:`cumulative_bayes_factor_events`), +inf when an
    ordering never gets there (paper Sec. V).
    """

    key: str
    title: str
    latex: str
    target: float


def detection_count(threshold=DETECTION_SNR):
    """The count of detected events, ``SNR_tot > threshold``."""
    return Count("n_detected", f"detected (SNR_tot > {threshold:g})", rf"$\rho_\mathrm{{tot}} > {threshold:g}$",
                 "snr_tot", threshold)


def memory_count(threshold):
    """The count of events with a loud memory, ``SNR_mem > threshold``."""
    return Count(f"n_snr_mem_gt_{threshold:g}", f"SNR_mem > {threshold:g}",
                 rf"$\rho_\mathrm{{mem}} > {threshold:g}$", "snr_mem", threshold)


def precision_counts(levels=PRECISION_LEVELS):
    """The counts of events reaching each amplitude precision, ``SNR_mem >= snr_for_precision(level)``."""
    return tuple(Count(f"n_precision_{round(100 * level)}", f"delta_gamma <= {round(100 * level)} %",
                       rf"$\delta\gamma \le {round(100 * level)}\,\%$", "snr_mem", float(snr), inclusive=True)
                 for level, snr in zip(levels, snr_for_precision(levels)))


def orphan_count(memory=ORPHAN_SNR[0], osc=ORPHAN_SNR[1]):
    """The count of orphan memories, ``SNR_mem > memory`` with ``SNR_osc < osc`` (docs/physics.md §11: an upper bound)."""
    if not memory >= OSC_MEMORY_SNR:  # a forecast computes SNR_osc only above it
        raise InputError(f"orphan_count(memory={memory!r}): give memory >= {OSC_MEMORY_SNR:g}, where SNR_osc is computed")
    return Count("n_orphan", f"orphans (SNR_mem > {memory:g}, SNR_osc < {osc:g})", rf"orphans ($\rho_\mathrm{{mem}} > "
                 rf"{memory:g}$, $\rho_\mathrm{{osc}} < {osc:g}$)", "snr_mem", memory, below=(("snr_osc", osc),))


def bayes_factor_events(target=BAYES_FACTOR_TARGET):
    """The cumulative-Bayes-factor statistic for ``sum log10 B_i > target``."""
    return BayesFactorEvents("bf_events", f"N_det for log10 B > {target:g}",
                             rf"$N$ for $\log_{{10}}\mathcal{{B}} > {target:g}$", target)


@dataclass(frozen=True)
class StatisticsTable:
    """Every per-universe statistic of a forecast, and which table or figure shows it.

    Attributes
    ----------
    detection : Count
        The detected events (also the events the cumulative Bayes factor runs over).
    memory : tuple of Count
        Loud-memory counts (the population table's columns and the histogram figure).
    precision : tuple of Count
        Amplitude-precision counts.
    bayes_factor : BayesFactorEvents
    max_snr_levels : tuple of float
        Levels x of P(max SNR_mem > x).
    orphan : Count
        The orphan memories (:func:`orphan_count`; counted last).
    """

    detection: Count
    memory: tuple
    precision: tuple
    bayes_factor: BayesFactorEvents
    max_snr_levels: tuple = MAX_SNR_LEVELS
    orphan: Count = orphan_count()

    @property
    def counts(self):
        """Every count, in column order."""
        return (self.detection, *self.memory, *self.precision, self.orphan)

    @property
    def quantiled(self):
        """The statistics summarised over universes by median and 2.5 / 97.5 % quantiles."""
        return (*self.counts, self.bayes_factor)

    @property
    def population_columns(self):
        """The columns of the paper-style population table."""
        return (self.detection, *self.memory, self.bayes_factor)

    @property
    def per_universe_keys(self):
        """The per-universe values of :func:`summarise_batch`, in order."""
        return ("universe", "n_events", *(c.key for c in self.counts), "max_snr_mem", self.bayes_factor.key,
                "n_bf_spread_held")

    @staticmethod
    def p_max_keys(level):
        """Summary keys of P(max SNR_mem > level) and of its binomial standard error."""
        return f"p_max_snr_mem_gt_{level}", f"p_max_snr_mem_gt_{level}_err"


#: The statistics of every forecast (read at call time by the counter and every writer).
STATISTICS = StatisticsTable(detection=detection_count(),
                             memory=tuple(memory_count(t) for t in MEMORY_SNR_THRESHOLDS),
                             precision=precision_counts(), bayes_factor=bayes_factor_events())


@numba.njit(cache=True)
def _splitmix64(state):
    """One step of SplitMix64 (Steele, Lea & Flood 2014): new state and a 64-bit output."""
    state = state + np.uint64(0x9E3779B97F4A7C15)
    z = state
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return state, z ^ (z >> np.uint64(31))


@numba.njit(cache=True)
def cumulative_bayes_factor_events(offsets, values, seeds, orderings, target, out):
    """Mean number of events needed for ``sum log10 B_i > target`` over random orderings, per universe.

    Parameters
    ----------
    offsets : int64 array, shape (U + 1,)
        Universe ``u`` owns ``values[offsets[u]:offsets[u + 1]]``.
    values : float64 array
        ``log10 B_i`` of the detected events.
    seeds : uint64 array, shape (U,)
        Seed of each universe's orderings.
    orderings : int
    target : float
    out : float64 array, shape (U,)
        Mean count over orderings; +inf when some ordering never exceeds ``target``.
    """
    n_universes = offsets.size - 1
    for u in range(n_universes):
        start, stop = offsets[u], offsets[u + 1]
        n = stop - start
        total = 0.0
        all_positive = True
        for i in range(start, stop):
            total += values[i]
            if values[i] < 0.0:
                all_positive = False
        if n == 0 or (all_positive and total <= target):
            out[u] = np.inf  # no ordering can get there
            continue
        index = np.arange(start, stop)
        state = seeds[u]
        sum_counts = 0.0
        never = False
        for _ in range(orderings):
            cumulative = 0.0
            reached = 0
            for k in range(n):
                # partial Fisher-Yates: a uniform random event among those not yet drawn
                state, bits = _splitmix64(state)
                j = k + int((bits >> np.uint64(11)) * (1.0 / 9007199254740992.0) * (n - k))
                index[k], index[j] = index[j], index[k]
                cumulative += values[index[k]]
                if cumulative > target:
                    reached = k + 1
                    break
            if reached == 0:
                never = True
                break
            sum_counts += reached
        out[u] = np.inf if never else sum_counts / orderings


def per_universe_counts(universe, mask, universes):
    """Number of draws with ``mask`` in each universe."""
    return np.bincount(universe[mask], minlength=universes).astype(np.int64)


def empty_draw_counts(universes):
    """Zeroed per-universe draw statistics (:func:`add_draw_counts`), in the order of
    ``STATISTICS.per_universe_keys``: ``n_events``, each count, ``max_snr_mem``."""
    out = {"n_events": np.zeros(universes, dtype=np.int64)}
    out.update({count.key: np.zeros(universes, dtype=np.int64) for count in STATISTICS.counts})
    out["max_snr_mem"] = np.zeros(universes)
    return out


def add_draw_counts(into, universe, draws):
    """Add draws to per-universe statistics (:func:`empty_draw_counts`): their number, each count of
    :data:`STATISTICS`, the largest SNR_mem.

    Integer sums and a maximum: adding a universe's draws in any pieces gives the same values, bit for
    bit, as adding them at once (what a streamed forecast relies on).

    Parameters
    ----------
    into : dict of ndarray
        Per-universe values, updated in place.
    universe : ndarray of int
        Universe of each draw (an index into ``into``'s arrays).
    draws : object with ``snr_tot``, ``snr_mem``, ``snr_osc``
    """
    n = into["n_events"].size
    into["n_events"] += np.bincount(universe, minlength=n)
    for count in STATISTICS.counts:
        into[count.key] += np.bincount(universe[count.mask(draws)], minlength=n)
    np.maximum.at(into["max_snr_mem"], universe, draws.snr_mem)


#: Detected draws whose log10 B are drawn at once (:class:`BayesFactorDraws`).
BAYES_FACTOR_SLICE = 2 ** 16


class BayesFactorDraws:
    """The cumulative Bayes factors of a batch of universes (paper Sec. V), from its detected draws given in
    parts, in the batch's order of draws.

    Each part's ``log10 B`` are drawn as it comes (:meth:`add`), from the batch's statistics stream: numpy
    fills a Normal sample value by value, so parts give the values of one draw over all of them. Only
    they and the draws' universes are held (:data:`DETECTED_BYTES` per draw) until :meth:`finish` places
    them universe by universe in the draws' order (the layout a stable sort by universe gives) and counts
    the events needed over random orderings.

    Parameters
    ----------
    universes : int
        Universes of the batch (at most :data:`memforecast.population.universes.UNIVERSE_BATCH`).
    stats_seed : numpy.random.SeedSequence
        The batch's statistics stream (the log10 B draws, then one orderings seed per universe).
    bf_noise : str or memforecast.physics.dispersion.DispersionModel
        As :func:`summarise_batch`.
    """

    def __init__(self, universes, stats_seed, bf_noise="mean"):
        self.universes = universes
        self.rng = np.random.default_rng(stats_seed)
        self.model = dispersion_model(bf_noise)
        self.parts = []
        self.held = np.zeros(universes, dtype=np.int64)

    def add(self, universe, snr_mem, mass_msun):
        """Add detected draws: universe (within the batch), SNR_mem and detector-frame mass of each."""
        for i in range(0, universe.size, BAYES_FACTOR_SLICE):  # a slice at a time: the work arrays stay small
            u = universe[i:i + BAYES_FACTOR_SLICE]
            log10_b, held = self.model.draw(snr_mem[i:i + BAYES_FACTOR_SLICE], mass_msun[i:i + BAYES_FACTOR_SLICE],
                                            self.rng)
            self.held += np.bincount(u[held], minlength=self.universes)
            self.parts.append((u.astype(np.uint8), np.asarray(log10_b, dtype=np.float64)))

    def finish(self, orderings=N_ORDERINGS):
        """``bf_events`` (the key of ``STATISTICS.bayes_factor``) and ``n_bf_spread_held`` of each universe;
        the parts are dropped as they are placed."""
        n, parts = self.universes, self.parts
        per_universe = sum((np.bincount(u, minlength=n) for u, _ in parts), np.zeros(n, dtype=np.int64))
        offsets = np.concatenate([[0], np.cumsum(per_universe)]).astype(np.int64)
        values, fill = np.empty(int(offsets[-1])), offsets[:-1].copy()
        while parts:
            universe, log10_b = parts.pop(0)
            order = np.argsort(universe, kind="stable")
            ordered, counts, start = log10_b[order], np.bincount(universe, minlength=n), 0
            for u in np.flatnonzero(counts):
                values[fill[u]:fill[u] + counts[u]] = ordered[start:start + counts[u]]
                fill[u] += counts[u]
                start += counts[u]
            del universe, log10_b, order, ordered
        seeds = self.rng.integers(0, 2**63, size=n, dtype=np.uint64)
        bf_events = np.empty(n)
        cumulative_bayes_factor_events(offsets, values, seeds, int(orderings), STATISTICS.bayes_factor.target,
                                       bf_events)
        return {STATISTICS.bayes_factor.key: bf_events, "n_bf_spread_held": self.held}


def summarise_batch(batch, mass_msun, bf_noise="mean", orderings=N_ORDERINGS):
    """Per-universe statistics of one :class:`memforecast.population.universes.UniverseBatch`.

    Parameters
    ----------
    batch : memforecast.population.universes.UniverseBatch
    mass_msun : ndarray
        Detector-frame total mass [Msun] of each population event (indexed by ``batch.event``),
        for a mass-dependent dispersion model.
    bf_noise : str or memforecast.physics.dispersion.DispersionModel
        Dispersion model of ``log10 B`` (:func:`memforecast.physics.dispersion.dispersion_model`).
    orderings : int
        Random orderings of the detected events per universe.

    Returns
    -------
    dict of ndarray, each of length ``batch.n_universes``
        ``STATISTICS.per_universe_keys``: ``universe, n_events``, each count of
        :data:`STATISTICS`, ``max_snr_mem``, ``bf_events``, ``n_bf_spread_held``.
    """
    n = batch.n_universes
    u = batch.universe
    out = {"universe": np.arange(batch.first, batch.first + n, dtype=np.int64)}
    out.update(empty_draw_counts(n))
    add_draw_counts(out, u, batch)
    sel = np.flatnonzero(STATISTICS.detection.mask(batch))
    bayes = BayesFactorDraws(n, batch.stats_seed, bf_noise)
    bayes.add(u[sel], batch.snr_mem[sel], np.asarray(mass_msun)[batch.event[sel]])
    out.update(bayes.finish(orderings))
    if batch.gaps is not None:
        out.update(gap_counts(batch))
    return out


class StreamedStatistics:
    """:func:`summarise_batch` of batches whose draws come in chunks (a streamed forecast), bit for bit.

    The draw counts and maxima are added as the chunks come (:func:`add_draw_counts`); of each batch
    only its detected draws' log10 B are held (:class:`BayesFactorDraws`) until its last chunk is in
    (:meth:`finish`).

    Parameters
    ----------
    universes : int
        Universes of the forecast (the chunks' ``universe`` indexes them).
    mass_msun : ndarray
        Detector-frame total mass of each population event.
    bf_noise, orderings
        As :func:`summarise_batch`.
    """

    def __init__(self, universes, mass_msun, bf_noise="mean", orderings=N_ORDERINGS):
        self.counts = empty_draw_counts(universes)
        self.mass_msun = np.asarray(mass_msun)
        self.bf_noise, self.orderings = bf_noise, orderings
        self.batches = {}

    def _batch(self, b, universes, stats_seed):
        if b not in self.batches:
            self.batches[b] = BayesFactorDraws(universes, stats_seed, self.bf_noise)
        return self.batches[b]

    def add(self, chunk):
        """Add a chunk of draws: ``chunk.universe`` (forecast-wide), ``event``, ``snr_tot``, ``snr_mem`` and
        ``pieces``, ``(b, first, universes, stats_seed, start, stop)``: batch ``b`` (universes ``first ..
        first + universes - 1``, statistics stream ``stats_seed``) owns draws ``start .. stop - 1`` of the
        chunk, the next of its draws in its own order."""
        add_draw_counts(self.counts, chunk.universe, chunk)
        sel = np.flatnonzero(STATISTICS.detection.mask(chunk))
        for b, first, universes, stats_seed, start, stop in chunk.pieces:
            lo, hi = np.searchsorted(sel, (start, stop))
            s = sel[lo:hi]
            self._batch(b, universes, stats_seed).add(chunk.universe[s] - first, chunk.snr_mem[s],
                                                      self.mass_msun[chunk.event[s]])

    def finish(self, b, first, universes, stats_seed):
        """The per-universe values of batch ``b`` (universes ``first .. first + universes - 1``), as
        :func:`summarise_batch` gives them; its held draws are dropped."""
        out = {"universe": np.arange(first, first + universes, dtype=np.int64)}
        out.update({key: values[first:first + universes] for key, values in self.counts.items()})
        out.update(self._batch(b, universes, stats_seed).finish(self.orderings))
        del self.batches[b]
        return out


#: Bytes a streamed forecast holds per detected draw until its batch is finished (:class:`BayesFactorDraws`:
#: its universe in the batch and its log10 B).
DETECTED_BYTES = 1 + 8


#: SNR_mem levels whose loud memories lost to gaps are counted (docs/gaps.md §5).
GAP_MEMORY_LEVELS = (3.0, 5.0)


def gap_counts(batch):
    """Per-universe counts of what data gaps did to a batch (``batch.gaps``; :mod:`memforecast.physics.gaps`).

    ``gap_segment_hit``: draws whose segment overlaps a gap; ``gap_memory_lost``: draws whose memory a
    gap removed; ``gap_detected_lost``: draws detected without gaps and not with them; for each level x
    of :data:`GAP_MEMORY_LEVELS`, ``nogap_mem_gt_x`` (draws with SNR_mem > x without gaps) and
    ``gap_mem_gt_x_lost`` (of those, the ones with SNR_mem <= x after them); ``gap_duty_cycle``.
    """
    g, u, n = batch.gaps, batch.universe, batch.n_universes
    out = {"gap_segment_hit": per_universe_counts(u, g["touched"], n),
           "gap_memory_lost": per_universe_counts(u, g["lost"] & (g["snr_mem"] > 0), n),
           "gap_detected_lost": per_universe_counts(u, (g["snr_tot"] > DETECTION_SNR)
                                                    & ~(batch.snr_tot > DETECTION_SNR), n)}
    for x in GAP_MEMORY_LEVELS:
        before = g["snr_mem"] > x
        out[f"nogap_mem_gt_{x:g}"] = per_universe_counts(u, before, n)
        out[f"gap_mem_gt_{x:g}_lost"] = per_universe_counts(u, before & ~(batch.snr_mem > x), n)
    out["gap_duty_cycle"] = np.asarray(g["duty_cycle"], dtype=float)
    return out


def gap_summary(per_universe):
    """Totals over universes of :func:`gap_counts`, the loud memories' lost fractions and the duty cycle."""
    out = {key: int(per_universe[key].sum()) for key in per_universe
           if key.startswith(("gap_", "nogap_")) and key != "gap_duty_cycle"}
    for x in GAP_MEMORY_LEVELS:
        before = out[f"nogap_mem_gt_{x:g}"]
        out[f"gap_mem_gt_{x:g}_lost_fraction"] = out[f"gap_mem_gt_{x:g}_lost"] / before if before else float("nan")
    duty = per_universe["gap_duty_cycle"]
    out["gap_duty_cycle_mean"] = float(np.mean(duty))
    out["gap_duty_cycle_lo"], out["gap_duty_cycle_hi"] = (float(v) for v in np.quantile(duty, (0.025, 0.975)))
    return out


def concatenate_batches(summaries):
    """Join the per-universe dicts of :func:`summarise_batch` in universe order."""
    keys = summaries[0].keys()
    return {k: np.concatenate([s[k] for s in summaries]) for k in keys}


def quantiles(values, probabilities=QUANTILES):
    """Quantiles with linear interpolation between order statistics; +inf if a neighbour used is +inf.

    (``numpy.quantile`` would give NaN between a finite value and +inf.)
    """
    x = np.sort(np.asarray(values, dtype=float))
    if x.size == 0:
        return tuple(math.nan for _ in probabilities)
    out = []
    for p in probabilities:
        position = p * (x.size - 1)
        lo = int(math.floor(position))
        hi = min(lo + 1, x.size - 1)
        frac = position - lo
        if math.isinf(x[lo]) or (frac > 0 and math.isinf(x[hi])):
            out.append(math.inf)
        else:
            out.append(float(x[lo] + frac * (x[hi] - x[lo])))
    return tuple(out)


def summarise(per_universe):
    """Statistics over universes of the per-universe values.

    Returns
    -------
    dict
        For each statistic of ``STATISTICS.quantiled``: ``{key}_median, {key}_lo, {key}_hi``
        (2.5 / 97.5 %); ``bf_never_fraction``; ``p_max_snr_mem_gt_{x}`` and
        ``p_max_snr_mem_gt_{x}_err`` (binomial standard error) for each level x;
        ``n_universes``; ``events_median``; ``n_bf_spread_held``.
    """
    table = STATISTICS
    n = per_universe["universe"].size
    out = {"n_universes": int(n), "events_median": quantiles(per_universe["n_events"], (0.5,))[0]}
    for statistic in table.quantiled:
        key = statistic.key
        med, lo, hi = quantiles(per_universe[key])
        out[f"{key}_median"], out[f"{key}_lo"], out[f"{key}_hi"] = med, lo, hi
    out["bf_never_fraction"] = float(np.mean(np.isinf(per_universe[table.bayes_factor.key])))
    for x in table.max_snr_levels:
        p = float(np.mean(per_universe["max_snr_mem"] > x))
        key, err_key = table.p_max_keys(x)
        out[key] = p
        out[err_key] = math.sqrt(p * (1.0 - p) / n)
    out["n_bf_spread_held"] = int(per_universe["n_bf_spread_held"].sum())
    if "gap_duty_cycle" in per_universe:
        out["gaps"] = gap_summary(per_universe)
    return out


# --- detection thresholds of a dispersion model (paper Table III) ------------------------

#: Masses [Msun] and one-sided Gaussian levels z of the paper's threshold table.
THRESHOLD_MASSES_MSUN = (1e5, 1e6, 1e7)
THRESHOLD_SIGMAS = (1, 2)


def detection_thresholds(model, masses_msun=THRESHOLD_MASSES_MSUN, sigmas=THRESHOLD_SIGMAS):
    """The SNR_mem thresholds of the paper's Table III for a dispersion model.

    For each mass and level z: ``below``, the SNR_mem under which detection (log10 B > 2)
    happens with probability < Phi(-z) (16 % at 1 sigma, 2.3 % at 2 sigma), and ``above``,
    the SNR_mem over which it fails with probability < Phi(-z).

    Parameters
    ----------
    model : str or memforecast.physics.dispersion.DispersionModel

    Returns
    -------
    list of dict
        ``mass_msun, sigma, tail_probability, below, above, spread_coefficient`` per row;
        ``spread_coefficient`` is the model's sd of log10 B at SNR_mem = 1 (the ``k`` of
        ``sd = k SNR_mem``).
    """
    from scipy.special import ndtr

    model = dispersion_model(model)
    rows = []
    for mass in masses_msun:
        k = float(model.sd(1.0, mass))
        for z in sigmas:
            tail = float(ndtr(-z))
            rows.append({"mass_msun": float(mass), "sigma": int(z), "tail_probability": tail,
                         "below": model.snr_at_detection_probability(tail, mass),
                         "above": model.snr_at_detection_probability(1.0 - tail, mass),
                         "spread_coefficient": k})
    return rows
