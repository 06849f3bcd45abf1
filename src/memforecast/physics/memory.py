"""Non-linear displacement memory from the oscillatory modes (BMS balance law).

The memory is the real (2,0) mode sourced by the energy flux of the
oscillatory modes.  memforecast uses the five-term truncation of the paper
(Eq. 5; Eq. 39 of Zosso et al.), with modes as ``r h / M`` and time in units
of ``M`` (the balance law is quadratic in ``h``: in physical units it carries
a factor ``d_L / c``, which geometric units absorb)::

    d h20_mem / dt = (1/7) sqrt(5/(6 pi)) |dh22|^2 - (1/14) sqrt(5/(6 pi)) |dh21|^2
                   + 5/(4 sqrt(42 pi)) (dh22 conj(dh32) + c.c.)
                   + 1/(2 sqrt(10 pi)) (dh33 conj(dh43) + c.c.)
                   - (2/11) sqrt(2/(15 pi)) |dh44|^2

Each term already counts the ``m < 0`` partners of the ``m > 0`` modes
(``h_{l,-m} = (-1)^l conj(h_lm)`` for non-precessing binaries).  Modes that a
waveform model lacks contribute nothing; :func:`memory_terms_used` says which
terms a mode set supports, and every grid records it.

``memory_terms="energy-flux"`` selects instead the full energy-flux sum over every pair of modes,
for every (l, m) memory mode (:mod:`memforecast.physics.memory_modes`, docs/physics.md §12):
the default of the precessing models, and selectable for the aligned ones.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import InputError

#: The five terms of the balance-law formula: name -> (mode a, mode b, coefficient, kind).
#: ``kind`` "square" means ``coefficient * |dh_a|^2``, "cross" ``coefficient * 2 Re(dh_a conj(dh_b))``.
MEMORY_TERMS = {
    "22": ((2, 2), (2, 2), math.sqrt(5.0 / (6.0 * math.pi)) / 7.0, "square"),
    "21": ((2, 1), (2, 1), -math.sqrt(5.0 / (6.0 * math.pi)) / 14.0, "square"),
    "22x32": ((2, 2), (3, 2), 5.0 / (4.0 * math.sqrt(42.0 * math.pi)), "cross"),
    "33x43": ((3, 3), (4, 3), 1.0 / (2.0 * math.sqrt(10.0 * math.pi)), "cross"),
    "44": ((4, 4), (4, 4), -(2.0 / 11.0) * math.sqrt(2.0 / (15.0 * math.pi)), "square"),
}

#: The memory-term selections: the five-term formula, its first term, and the full energy-flux sum.
MEMORY_TERM_SETS = ("all", "22", "energy-flux")


def memory_terms_used(modes, terms="all"):
    """Names of the balance-law terms that the given modes can feed.

    Parameters
    ----------
    modes : iterable of (l, m)
        Oscillatory modes available (m > 0).
    terms : {"all", "22", "energy-flux"}
        ``"22"`` keeps only the first term (the paper's NRHybSur (2,2) runs); ``"energy-flux"`` is the full
        sum (:mod:`memforecast.physics.memory_modes`), which every mode set with (2,2) feeds.

    Returns
    -------
    list of str
        Keys of :data:`MEMORY_TERMS`, in formula order; ``["energy-flux"]`` for the full sum.
    """
    if terms not in MEMORY_TERM_SETS:
        raise InputError(f"unknown memory terms {terms!r}; use 'all' (5-term formula), '22' (first term only) "
                         "or 'energy-flux' (the full sum, every memory mode)", parameter="memory_terms")
    available = set(modes)
    if terms == "energy-flux":
        return ["energy-flux"] if (2, 2) in available else []
    names = ["22"] if terms == "22" else list(MEMORY_TERMS)
    return [n for n in names if MEMORY_TERMS[n][0] in available and MEMORY_TERMS[n][1] in available]


def mode_derivatives(times, modes):
    """Time derivatives of the modes from a cubic spline (4th-order accurate).

    Parameters
    ----------
    times : ndarray
        Sample times [M], increasing.
    modes : dict
        ``{(l, m): complex ndarray}``.

    Returns
    -------
    dict
        ``{(l, m): d h_lm / dt}`` in the units of the input per unit time.
    """
    t = np.asarray(times, dtype=float)
    return {lm: CubicSpline(t, np.asarray(h)).derivative()(t) for lm, h in modes.items()}


def memory_rate(times, modes, terms="all", derivatives=None):
    """Time derivative of the (2,0) memory, ``d h20_mem / dt`` (paper Eq. 5).

    Parameters
    ----------
    times : ndarray
        Sample times [M].
    modes : dict
        ``{(l, m): complex ndarray}`` for m > 0, as ``r h / M``.
    terms : {"all", "22"}
        Which terms of the balance-law formula to keep.
    derivatives : dict, optional
        Precomputed :func:`mode_derivatives`.

    Returns
    -------
    ndarray
        Real ``d h20_mem / dt`` per unit time [1/M].
    """
    if terms == "energy-flux":
        raise InputError("memory_rate() is the five-term (2,0) rate; the full energy-flux sum of every memory mode "
                         "is memforecast.physics.memory_modes.memory_mode_rates", parameter="terms")
    names = memory_terms_used(modes, terms)
    if not names:
        raise InputError("no memory term can be formed: the (2,2) mode is missing from the modes given")
    if derivatives is None:
        needed = {lm for n in names for lm in MEMORY_TERMS[n][:2]}
        derivatives = mode_derivatives(times, {lm: modes[lm] for lm in needed})
    rate = np.zeros(len(times))
    for name in names:
        a, b, coefficient, kind = MEMORY_TERMS[name]
        if kind == "square":
            rate += coefficient * np.abs(derivatives[a]) ** 2
        else:
            rate += coefficient * 2.0 * np.real(derivatives[a] * np.conj(derivatives[b]))
    return rate


def displacement_memory(times, modes, terms="all"):
    """Real (2,0) displacement memory ``h20_mem(t)`` (paper Eq. 5).

    Integrates :func:`memory_rate` from the first sample (trapezoid rule on
    the spline-differentiated modes), so the memory is zero at ``times[0]``.

    Parameters
    ----------
    times : ndarray
        Sample times [M], increasing.
    modes : dict
        ``{(l, m): complex ndarray}`` for m > 0, as ``r h / M`` (LAL convention).
    terms : {"all", "22"}
        ``"all"``: the five-term formula; ``"22"``: its first term only.

    Returns
    -------
    ndarray
        Real ``h20_mem`` in the units of the input modes.
    """
    t = np.asarray(times, dtype=float)
    rate = memory_rate(t, modes, terms)
    out = np.empty_like(rate)
    out[0] = 0.0
    np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t), out=out[1:])
    return out
