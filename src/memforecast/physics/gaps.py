"""Data gaps: gap models, their realisation over a mission, and the rule that applies them to events.

Off by default (the paper's convention: LISA records every second). ``forecast --gaps MODEL``
takes a named model (:data:`GAP_MODELS`), ``--gaps FILE`` a CSV of gap start and end times in
mission time [s], ``--duty-cycle F`` random gaps of a named model's length mix with its rates
rescaled to reach the duty cycle ``F`` (docs/gaps.md §2).

Each universe gets its own realisation, drawn from its own random stream (planned gaps periodic
with a random phase, unplanned ones at Poisson times). An event whose analysed segment
``[t_c + t_start, t_c + t_end]`` (:meth:`memforecast.grid.SNRGrid.segment_bounds_s`) overlaps a
gap loses its memory when a gap covers the merger window :data:`MERGER_WINDOW_M`, and keeps
the part of ``SNR_tot^2`` outside the gaps (:func:`apply_rule`; docs/gaps.md §3).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass

import numpy as np

from ..constants import MSUN_S, YEAR_S
from ..errors import InputError

HOUR_S = 3600.0


@dataclass(frozen=True)
class GapClass:
    """One kind of gap: its rate [1/yr], its length [h], planned (periodic) or not (Poisson)."""

    name: str
    planned: bool
    rate_per_year: float
    duration_h: float


@dataclass(frozen=True)
class GapModel:
    """A named set of gap classes, with where its numbers come from."""

    name: str
    source: str
    classes: tuple
    placement: str = ("planned classes periodic (period 1 yr / rate) with a uniformly random phase; "
                      "unplanned ones at Poisson times (count Poisson(rate x T), starts uniform over the mission)")

    @property
    def covered_fraction(self):
        """Sum of rate x length over the classes, as a fraction of time (overlaps counted twice)."""
        return sum(c.rate_per_year * c.duration_h * HOUR_S for c in self.classes) / YEAR_S

    @property
    def expected_duty_cycle(self):
        r"""Expected fraction of time outside the gaps of a realisation (:func:`realise_model`), overlaps merged.

        Each class covers a fraction :math:`p_c` = rate x length of the time, independently of the
        others: a planned class (periodic, random phase) leaves :math:`1 - p_c` of it, an unplanned one
        (Poisson times) :math:`e^{-p_c}`, so the expectation is
        :math:`\prod_\mathrm{planned} (1 - p_c) \prod_\mathrm{unplanned} e^{-p_c}`
        (mission edges neglected; docs/gaps.md §1).
        """
        out = 1.0
        for c in self.classes:
            p = c.rate_per_year * c.duration_h * HOUR_S / YEAR_S
            out *= (1.0 - p) if c.planned else math.exp(-p)
        return out

    def to_dict(self):
        return {"name": self.name, "source": self.source, "placement": self.placement,
                "classes": [{"name": c.name, "planned": c.planned, "rate_per_year": c.rate_per_year,
                             "duration_h": c.duration_h} for c in self.classes],
                "nominal_duty_cycle": 1.0 - self.covered_fraction}


LISA_GAP_SOURCE = (
    "the 'realistic' gap definitions of the lisa-gap package (PyPI lisa-gap 0.4.5, code by E. Castelli, "
    "adapted by O. Burke; its GPU test script, 'Realistic LISA gap definitions (from notebook)', and its docs). "
    "The package cites no ESA mission document for them: their provenance is unverified. Their sum, ~83 % "
    "duty cycle ignoring overlaps, agrees with the ~84 % target of Burke, Muratore & Woan 2025 (arXiv:2510.06406)")

#: Named gap models of ``--gaps`` (docs/gaps.md §1); ``none`` is the paper's convention.
GAP_MODELS = {
    "lisa-gap-realistic": GapModel("lisa-gap-realistic", LISA_GAP_SOURCE, (
        GapClass("antenna repointing", True, 26.0, 3.3),
        GapClass("TM stray potential", True, 2.0, 24.0),
        GapClass("TTL calibration", True, 4.0, 48.0),
        GapClass("platform safe mode", False, 3.0, 60.0),
        GapClass("payload safe mode", False, 4.0, 66.0),
        GapClass("QPD loss micrometeoroid", False, 5.0, 24.0),
        GapClass("HR GRS loss micrometeoroid", False, 19.0, 24.0),
        GapClass("WR GRS loss micrometeoroid", False, 6.0, 24.0),
    )),
}
#: The model whose length mix ``--duty-cycle`` uses.
DUTY_CYCLE_BASE = "lisa-gap-realistic"

#: Merger window [M] about the (2,2) peak: a gap overlapping it removes the memory (docs/gaps.md §3;
#: measured with scripts/gaps_masked_segment.py --edges: a gap ending 100 M before the peak keeps
#: >= 99 % of SNR_mem, one starting 50 M after it keeps ~50 %, one from the peak on keeps <= 12 %).
MERGER_WINDOW_M = (-50.0, 50.0)

#: Fraction of SNR_tot^2 accumulated before time t (the profile C of docs/gaps.md §3), measured with
#: the direct SNR of the paper's reference binary (q = 1.5, chi = 0.4, sky and angles of
#: memforecast.physics.params.REFERENCE_BINARY) with one-sided gaps before and after t, their edges Planck-tapered
#: over the segment's start taper (scripts/gaps_masked_segment.py print_profile): rows log10 M (detector frame),
#: columns :data:`PROFILE_TIMES`; regenerate with ``python scripts/gaps_masked_segment.py --profile``.
PROFILE_LOG10_MASS = (4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 7.5, 8.0)
#: Times of the profile: negative ones as a fraction of the segment's pre-merger length
#: (``t / |t_start|``, in [-1, 0]), positive ones in M after the peak.
PROFILE_TIMES = (-1.0, -0.8, -0.6, -0.4, -0.3, -0.2, -0.1, -0.05, 0.0, 25.0, 50.0, 100.0, 200.0)
PROFILE = (
    (0.0000, 0.0000, 0.0260, 0.0364, 0.0600, 0.1088, 0.2980, 0.4807, 0.5167, 0.5452, 0.6906, 0.9975, 1.0000),  # log10 M = 4
    (0.0000, 0.1767, 0.4498, 0.6763, 0.7674, 0.8358, 0.8693, 0.8910, 0.8978, 0.9061, 0.9337, 0.9995, 1.0000),  # log10 M = 4.5
    (0.0000, 0.1238, 0.3561, 0.5997, 0.7154, 0.8110, 0.9128, 0.9412, 0.9581, 0.9721, 0.9907, 1.0000, 1.0000),  # log10 M = 5
    (0.0000, 0.0731, 0.2207, 0.4000, 0.5126, 0.6373, 0.7997, 0.8530, 0.8976, 0.9420, 0.9821, 1.0000, 1.0000),  # log10 M = 5.5
    (0.0000, 0.0240, 0.0825, 0.1820, 0.2691, 0.3855, 0.6095, 0.7136, 0.7771, 0.8445, 0.9275, 0.9997, 1.0000),  # log10 M = 6
    (0.0000, 0.0011, 0.0044, 0.0109, 0.0202, 0.0391, 0.2560, 0.4841, 0.5423, 0.5921, 0.7462, 0.9984, 1.0000),  # log10 M = 6.5
    (0.0000, 0.0001, 0.0004, 0.0011, 0.0023, 0.0048, 0.1130, 0.4106, 0.5042, 0.5207, 0.6300, 0.9956, 1.0000),  # log10 M = 7
    (0.0000, 0.0000, 0.0000, 0.0001, 0.0003, 0.0008, 0.0841, 0.3922, 0.4985, 0.5097, 0.6060, 0.9948, 1.0000),  # log10 M = 7.5
    (0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0588, 0.3749, 0.4953, 0.5020, 0.5845, 0.9942, 1.0000),  # log10 M = 8
)
"""The profile's values, one row per :data:`PROFILE_LOG10_MASS` and one column per :data:`PROFILE_TIMES` (the comment above)."""


def _profile_table():
    return np.asarray(PROFILE, dtype=float)


@dataclass
class GapSetting:
    """What ``--gaps`` / ``--duty-cycle`` asked for: a model to realise per universe, or fixed gaps.

    Attributes
    ----------
    label : str
        ``lisa-gap-realistic``, ``duty-cycle=0.75 (lisa-gap-realistic mix)`` or the file's name.
    model : GapModel or None
        Realised per universe (None for a file).
    rate_scale : float
        Factor on the model's rates (1 for a named model).
    fixed : ndarray, shape (n, 2), or None
        The file's gaps [s] in mission time, merged (the same in every universe).
    target_duty_cycle : float or None
    """

    label: str
    model: GapModel = None
    rate_scale: float = 1.0
    fixed: np.ndarray = None
    target_duty_cycle: float = None
    path: str = None

    def realise(self, rng, years):
        """Sorted, merged gaps [s] of one universe over ``[0, years yr]``, shape (n, 2)."""
        if self.fixed is not None:
            return self.fixed
        return realise_model(self.model, years, rng, self.rate_scale)

    def to_dict(self):
        out = {"label": self.label, "target_duty_cycle": self.target_duty_cycle}
        if self.model is not None:
            out["model"] = self.model.to_dict()
            out["rate_scale"] = self.rate_scale
            if self.rate_scale != 1.0:
                out["model"]["placement"] = ("every class at Poisson times, the rates scaled by rate_scale so that "
                                             "the expected covered fraction 1 - exp(-rate_scale x sum(rate x length)) "
                                             "is 1 - target_duty_cycle")
        if self.fixed is not None:
            out["file"] = self.path
            out["n_gaps"] = int(self.fixed.shape[0])
        out["rule"] = RULE
        return out


#: The rule, in words (forecast.json).
RULE = ("an event whose analysed segment [t_c + t_start, t_c + t_end] overlaps a gap loses its memory "
        f"(SNR_mem = 0) if a gap overlaps the merger window [{MERGER_WINDOW_M[0]:g}, {MERGER_WINDOW_M[1]:g}] M "
        "about the (2,2) peak; SNR_tot keeps the part of SNR_tot^2 outside the gaps, from the reference binary's "
        "profile of SNR_tot^2 in time (docs/gaps.md §3)")


def realise_model(model, years, rng, rate_scale=1.0):
    """One realisation of a gap model over ``[0, years]`` years [s], sorted and merged.

    With ``rate_scale == 1`` planned classes are periodic with a random phase and unplanned ones
    at Poisson times; with any other scale (``--duty-cycle``) every class is at Poisson times.
    Gaps running past the mission's end are cut there.
    """
    span = float(years) * YEAR_S
    starts, lengths = [], []
    for c in model.classes:
        length = c.duration_h * HOUR_S
        rate = c.rate_per_year * rate_scale / YEAR_S
        if c.planned and rate_scale == 1.0:
            period = 1.0 / rate
            phase = rng.random() * period
            s = np.arange(phase, span, period)
        else:
            s = np.sort(rng.random(rng.poisson(rate * span)) * span)
        starts.append(s)
        lengths.append(np.full(s.size, length))
    start = np.concatenate(starts) if starts else np.empty(0)
    end = np.minimum(start + np.concatenate(lengths), span) if starts else np.empty(0)
    return merge_intervals(np.stack([start, end], axis=1) if start.size else np.empty((0, 2)))


def merge_intervals(gaps):
    """Sorted union of intervals, shape (n, 2)."""
    gaps = np.asarray(gaps, dtype=float).reshape(-1, 2)
    if gaps.shape[0] == 0:
        return gaps
    gaps = gaps[np.argsort(gaps[:, 0], kind="stable")]
    out = [list(gaps[0])]
    for a, b in gaps[1:]:
        if a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return np.asarray(out)


def duty_cycle(gaps, years):
    """Fraction of ``[0, years]`` years outside the (merged) gaps."""
    span = float(years) * YEAR_S
    g = np.clip(np.asarray(gaps, dtype=float).reshape(-1, 2), 0.0, span)
    return 1.0 - float(np.sum(g[:, 1] - g[:, 0])) / span


def read_gap_file(path):
    """Gaps [s] in mission time from a CSV file with a header ``start_s,end_s`` (merged, sorted).

    Lines starting with ``#`` are comments. Every refusal names the file, the line, the column and
    the fix.
    """
    if not os.path.isfile(path):
        raise InputError(f"`gaps={path!r}`: no such gap model or file; give one of {gap_choices()} or a CSV file "
                         "with a header start_s,end_s", parameter="gaps")
    rows = []
    with open(path, newline="") as handle:
        lines = [(n, line) for n, line in enumerate(handle, start=1) if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{path}: empty; give a header line start_s,end_s and one gap per line (mission time [s])")
    header_line, header = lines[0]
    names = [h.strip() for h in next(csv.reader([header]))]
    if "start_s" not in names or "end_s" not in names:
        raise InputError(f"{path}: line {header_line}: header {header.strip()!r} lacks start_s and end_s; the first "
                         "line must name the columns, e.g. start_s,end_s (gap start and end in mission time [s])")
    columns = {name: names.index(name) for name in ("start_s", "end_s")}
    for n, line in lines[1:]:
        fields = next(csv.reader([line]))
        values = []
        for name, col in columns.items():
            if col >= len(fields):
                raise InputError(f"{path}: line {n}: has {len(fields)} columns, {name} is column {col + 1}; "
                                 "give both start_s and end_s on every line")
            text = fields[col].strip()
            try:
                value = float(text)
            except ValueError:
                raise InputError(f"{path}: line {n}, column {col + 1} ({name}): {text!r} is not a number; "
                                 "give seconds of mission time") from None
            if not math.isfinite(value) or value < 0:
                raise InputError(f"{path}: line {n}, column {col + 1} ({name}): {text!r}; give a finite time >= 0 "
                                 "[s] from the mission's start")
            values.append(value)
        if not values[1] > values[0]:
            raise InputError(f"{path}: line {n}: end_s {values[1]!r} is not after start_s {values[0]!r}; "
                             "give each gap as start_s,end_s with end_s > start_s")
        rows.append(values)
    return merge_intervals(np.asarray(rows) if rows else np.empty((0, 2)))


def gap_choices():
    """The gap choices given by name: ``"none"`` and each named gap model (:data:`GAP_MODELS`)."""
    return ("none",) + tuple(GAP_MODELS)


def gap_setting(gaps=None, duty_cycle_target=None):
    """The :class:`GapSetting` of ``--gaps`` and ``--duty-cycle``, or None for no gaps.

    Raises
    ------
    InputError
        Both given, a duty cycle outside (0, 1], an unknown name that is not a file, a bad file.
    """
    if duty_cycle_target is not None:
        if gaps not in (None, "none"):
            raise InputError(f"`gaps={gaps}` and `duty_cycle={duty_cycle_target}` both given; choose one",
                             parameter=("gaps", "duty_cycle"))
        f = float(duty_cycle_target)
        if not 0.0 < f <= 1.0:
            raise InputError(f"`duty_cycle={duty_cycle_target!r}`: give a fraction in (0, 1], e.g. 0.75",
                             parameter="duty_cycle")
        if f == 1.0:
            return None
        base = GAP_MODELS[DUTY_CYCLE_BASE]
        scale = -math.log(f) / base.covered_fraction
        return GapSetting(label=f"duty-cycle={f:g} ({base.name} mix)", model=base, rate_scale=scale,
                          target_duty_cycle=f)
    if gaps is None or gaps == "none":
        return None
    if gaps in GAP_MODELS:
        return GapSetting(label=gaps, model=GAP_MODELS[gaps])
    return GapSetting(label=os.path.basename(gaps), fixed=read_gap_file(gaps), path=os.path.abspath(gaps))


def snr_tot_profile(mass_msun, t_rel_s, t_start_s):
    """Fraction of an event's SNR_tot^2 accumulated before ``t_rel_s`` (relative to its merger) [0, 1].

    Interpolated (linearly in log10 M and in :data:`PROFILE_TIMES`' coordinate) in :data:`PROFILE`;
    before the segment 0, after its last tabulated time 1.
    """
    table = _profile_table()
    m_s = np.asarray(mass_msun, dtype=float) * MSUN_S
    t = np.asarray(t_rel_s, dtype=float)
    x = np.where(t < 0, t / np.abs(t_start_s), t / m_s)
    times = np.asarray(PROFILE_TIMES)
    lm = np.clip(np.log10(mass_msun), PROFILE_LOG10_MASS[0], PROFILE_LOG10_MASS[-1])
    fm = np.interp(lm, PROFILE_LOG10_MASS, np.arange(len(PROFILE_LOG10_MASS)))
    i = np.minimum(fm.astype(int), len(PROFILE_LOG10_MASS) - 2)
    w = fm - i
    xc = np.clip(x, times[0], times[-1])
    j = np.clip(np.searchsorted(times, xc, side="right") - 1, 0, times.size - 2)
    v = (xc - times[j]) / (times[j + 1] - times[j])
    value = ((1 - w) * ((1 - v) * table[i, j] + v * table[i, j + 1])
             + w * ((1 - v) * table[i + 1, j] + v * table[i + 1, j + 1]))
    return np.where(x <= times[0], 0.0, np.where(x >= times[-1], 1.0, value))


def apply_rule(snr_tot, snr_mem, t_c, t_start_s, t_end_s, mass_msun, gaps, universe):
    """The gap rule (module docstring) applied to draws.

    Parameters
    ----------
    snr_tot, snr_mem, t_c, t_start_s, t_end_s, mass_msun : ndarray, shape (n,)
        Per draw: SNRs without gaps, merger time in mission time [s], the segment's bounds about the
        merger [s], detector-frame mass [Msun].
    gaps : list of ndarray, shape (k, 2)
        Each universe's sorted, merged gaps [s].
    universe : ndarray of int, shape (n,)
        Index into ``gaps`` of each draw.

    Returns
    -------
    snr_tot, snr_mem : ndarray
        After the gaps.
    lost : ndarray of bool
        Draws whose merger window a gap overlaps (memory lost).
    touched : ndarray of bool
        Draws whose segment a gap overlaps.
    """
    snr_tot, snr_mem = np.array(snr_tot, dtype=float), np.array(snr_mem, dtype=float)
    n = snr_tot.size
    seg_a, seg_b = t_c + t_start_s, t_c + t_end_s
    m_s = np.asarray(mass_msun, dtype=float) * MSUN_S
    win_a, win_b = t_c + MERGER_WINDOW_M[0] * m_s, t_c + MERGER_WINDOW_M[1] * m_s
    universe = np.asarray(universe, dtype=np.int64)
    first = np.zeros(n, dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum([g.shape[0] for g in gaps])]).astype(np.int64)
    flat = np.concatenate([np.asarray(g, dtype=float).reshape(-1, 2) for g in gaps] + [np.empty((0, 2))])
    for u in np.unique(universe):
        g = flat[offsets[u]:offsets[u + 1]]
        if not g.shape[0]:
            continue
        rows = np.flatnonzero(universe == u)
        i0 = np.searchsorted(g[:, 1], seg_a[rows], side="right")   # first gap ending after the segment starts
        i1 = np.searchsorted(g[:, 0], seg_b[rows], side="left")    # gaps starting before the segment ends
        first[rows] = offsets[u] + i0
        count[rows] = np.maximum(i1 - i0, 0)
    touched = count > 0
    lost = np.zeros(n, dtype=bool)
    removed = np.zeros(n)
    for k in range(int(count.max()) if n else 0):
        rows = np.flatnonzero(count > k)
        a, b = flat[first[rows] + k, 0], flat[first[rows] + k, 1]
        lost[rows] |= (a < win_b[rows]) & (b > win_a[rows])
        t0 = np.maximum(a, seg_a[rows]) - t_c[rows]
        t1 = np.minimum(b, seg_b[rows]) - t_c[rows]
        removed[rows] += (snr_tot_profile(mass_msun[rows], t1, t_start_s[rows])
                          - snr_tot_profile(mass_msun[rows], t0, t_start_s[rows]))
    snr_tot = snr_tot * np.sqrt(np.clip(1.0 - removed, 0.0, 1.0))
    snr_mem = np.where(lost, 0.0, snr_mem)
    return snr_tot, snr_mem, lost, touched
