r"""The energy-flux memory of any set of modes: every (l, m) memory mode, no symmetry assumed.

The electric (displacement) memory sourced by the energy flux of the oscillatory modes (the BMS
balance law; Mitman et al. 2020, arXiv:2011.01309, Eq. 17b, the ``J_E`` of ``sxs.waveforms.memory``),
with modes as ``r h / M`` in LAL's convention (``h+ - i hx = sum h_lm -2Y_lm``) and time in ``M``
(docs/physics.md §12)::

    d h^mem_lm / dt = sqrt((l-2)! / (l+2)!)  sum_{l1 m1 l2 m2}  C(l1 m1, l2 m2; l)  dh_{l1 m1} conj(dh_{l2 m2})

    C = (-1)^(m2+m) sqrt((2 l1+1)(2 l2+1)(2 l+1) / (4 pi)) (l1 l2 l; m1 -m2 -m) (l1 l2 l; 2 -2 0),   m = m1 - m2

with ``(l1 l2 l; m1 m2 m3)`` the Wigner 3j symbols.  Every pair of the modes given enters, each
``m`` (negative and zero included) as given: for a precessing binary the ``m < 0`` modes are not the
mirror images of the ``m > 0`` ones.  With the (2, +-2) modes alone the (2, 0) coefficient is
``(1/7) sqrt(5 / (6 pi))``, the first term of the paper's five-term formula
(:mod:`memforecast.physics.memory`), and the other four terms are the sum's coefficients of their
products; the sum also holds the products the truncation leaves out (``|dh33|^2``, ``|dh32|^2``,
``dh21 conj(dh32)``, ...; docs/validation.md §10 measures them).

The 3j symbols are computed exactly (Racah's formula in integers and fractions, one rounding at the
end) and cached, as is the table of coefficients of each mode set.  The derivatives and the
integration are those of the five-term code (cubic spline, trapezoid from the first sample).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from fractions import Fraction
from typing import Any

import numpy as np

from ..errors import InputError
from .memory import mode_derivatives

#: The memory terms of the full sum: ``"energy-flux"`` (docs/physics.md §12).
FULL_MEMORY_TERMS = ("energy-flux",)
#: Highest memory degree computed by default.
DEFAULT_ELL_MAX = 4


@functools.lru_cache(maxsize=None)
def wigner_3j(j1: int, j2: int, j3: int, m1: int, m2: int, m3: int) -> float:
    """The Wigner 3j symbol ``(j1 j2 j3; m1 m2 m3)`` for integer arguments, exact until its one rounding.

    Racah's formula (e.g. Edmonds 1957, Eq. 3.7.3): the sum is an exact ``fractions.Fraction`` and the
    square root of the exact prefactor is taken once, so the symbol is the exact value rounded.

    Returns
    -------
    float
        0 where the selection rules (``m1 + m2 + m3 = 0``, the triangle, ``|mi| <= ji``) fail.
    """
    if m1 + m2 + m3 != 0 or not abs(j1 - j2) <= j3 <= j1 + j2:
        return 0.0
    if abs(m1) > j1 or abs(m2) > j2 or abs(m3) > j3:
        return 0.0
    f = math.factorial
    prefactor = Fraction(f(j1 + j2 - j3) * f(j1 - j2 + j3) * f(-j1 + j2 + j3), f(j1 + j2 + j3 + 1))
    prefactor *= f(j1 + m1) * f(j1 - m1) * f(j2 + m2) * f(j2 - m2) * f(j3 + m3) * f(j3 - m3)
    k_min = max(0, j2 - j3 - m1, j1 - j3 + m2)
    k_max = min(j1 + j2 - j3, j1 - m1, j2 + m2)
    total = Fraction(0)
    for k in range(k_min, k_max + 1):
        total += Fraction((-1) ** k, f(k) * f(j1 + j2 - j3 - k) * f(j1 - m1 - k) * f(j2 + m2 - k)
                          * f(j3 - j2 + m1 + k) * f(j3 - j1 - m2 + k))
    if total == 0:
        return 0.0
    sign = -1.0 if (j1 - j2 - m3) % 2 else 1.0
    # sqrt(prefactor) * total, exactly: sign(total) sqrt(prefactor * total^2)
    value = math.sqrt(prefactor * total * total)
    return sign * (value if total > 0 else -value)


@functools.lru_cache(maxsize=None)
def pair_coefficient(l1: int, m1: int, l2: int, m2: int, l: int) -> float:
    """The coefficient of ``dh_{l1 m1} conj(dh_{l2 m2})`` in ``d h^mem_{l, m1 - m2} / dt`` (docs/physics.md §12).

    Returns
    -------
    float
        ``sqrt((l-2)!/(l+2)!) C(l1 m1, l2 m2; l)``; 0 where a 3j symbol vanishes.
    """
    m = m1 - m2
    if l < 2 or abs(m) > l:
        return 0.0
    spin = wigner_3j(l1, l2, l, 2, -2, 0)
    if spin == 0.0:
        return 0.0
    orbital = wigner_3j(l1, l2, l, m1, -m2, -m)
    if orbital == 0.0:
        return 0.0
    norm = math.sqrt(math.factorial(l - 2) / math.factorial(l + 2))
    sign = -1.0 if (m2 + m) % 2 else 1.0
    return norm * sign * math.sqrt((2 * l1 + 1) * (2 * l2 + 1) * (2 * l + 1) / (4.0 * math.pi)) * spin * orbital


@functools.lru_cache(maxsize=64)
def coefficient_table(modes: tuple, ell_max: int = DEFAULT_ELL_MAX) -> tuple:
    """The non-zero coefficients of a mode set, cached per set (docs/physics.md §12).

    Parameters
    ----------
    modes : tuple of (l, m)
        The oscillatory modes, in a fixed order.
    ell_max : int
        Highest memory degree ``l``.

    Returns
    -------
    tuple
        ``((i, j, ((l, m, coefficient), ...)), ...)``: for each ordered pair of mode indices whose
        product feeds some memory mode, the memory modes it feeds and with what coefficient.
    """
    out = []
    for i, (l1, m1) in enumerate(modes):
        for j, (l2, m2) in enumerate(modes):
            m = m1 - m2
            fed = tuple((l, m, c) for l in range(max(2, abs(m)), ell_max + 1)
                        if (c := pair_coefficient(l1, m1, l2, m2, l)) != 0.0)
            if fed:
                out.append((i, j, fed))
    return tuple(out)


def memory_mode_list(ell_max: int = DEFAULT_ELL_MAX) -> tuple:
    """The memory modes ``(l, m)``, ``2 <= l <= ell_max``, ``|m| <= l``, in order of l then m."""
    return tuple((l, m) for l in range(2, ell_max + 1) for m in range(-l, l + 1))


def _check_modes(times, modes, ell_max, terms):
    if terms not in FULL_MEMORY_TERMS:
        raise InputError(f"unknown memory terms {terms!r} of the full sum; use 'energy-flux' (the spin-memory "
                         "term is not implemented)", parameter="terms")
    if isinstance(ell_max, bool) or not isinstance(ell_max, (int, np.integer)) or ell_max < 2:
        raise InputError(f"`ell_max={ell_max!r}` must be a whole number >= 2 (the memory's lowest degree is 2)",
                         parameter="ell_max")
    if not isinstance(modes, Mapping) or not modes:
        raise InputError("`modes` must be a non-empty mapping {(l, m): complex array}", parameter="modes")
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or t.size < 4 or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        raise InputError("`times` must be a 1-d array of at least 4 finite, increasing samples", parameter="times")
    for key, h in modes.items():
        if (not isinstance(key, tuple) or len(key) != 2 or not all(isinstance(k, (int, np.integer)) for k in key)
                or key[0] < 2 or abs(key[1]) > key[0]):
            raise InputError(f"mode key {key!r} is not an (l, m) with l >= 2 and |m| <= l", parameter="modes")
        array = np.asarray(h)
        if array.shape != t.shape:
            raise InputError(f"mode {key} has shape {array.shape}, but `times` has {t.shape}", parameter="modes")
        if not np.all(np.isfinite(array)):
            raise InputError(f"mode {key} holds a NaN or an infinity", parameter="modes")
    return t


def memory_mode_rates(times, modes, ell_max=DEFAULT_ELL_MAX, terms="energy-flux", derivatives=None):
    """Time derivatives of every memory mode, ``d h^mem_lm / dt`` (docs/physics.md §12).

    Parameters
    ----------
    times : ndarray
        Sample times [M], increasing.
    modes : dict
        ``{(l, m): complex ndarray}``, any ``m`` (as ``r h / M``, LAL convention); nothing is
        assumed of the modes not given (they are taken as zero).
    ell_max : int
        Highest memory degree.
    terms : {"energy-flux"}
        The energy-flux term of the balance law.
    derivatives : dict, optional
        Precomputed :func:`memforecast.physics.memory.mode_derivatives`.

    Returns
    -------
    dict
        ``{(l, m): complex ndarray}`` for every ``2 <= l <= ell_max``, ``|m| <= l`` [1/M].
    """
    t = _check_modes(times, modes, ell_max, terms)
    modes = dict(modes)
    keys = tuple(sorted(modes))
    if derivatives is None:
        derivatives = mode_derivatives(t, modes)
    dh = [np.asarray(derivatives[k], dtype=complex) for k in keys]
    rates = {lm: np.zeros(t.size, dtype=complex) for lm in memory_mode_list(int(ell_max))}
    for i, j, fed in coefficient_table(keys, int(ell_max)):
        product = dh[i] * np.conj(dh[j])
        for l, m, c in fed:
            rates[(l, m)] += c * product
    return rates


def integrate_rates(times, rates):
    """Cumulative trapezoid of each rate from the first sample (the memory is 0 at ``times[0]``)."""
    t = np.asarray(times, dtype=float)
    dt = np.diff(t)
    out = {}
    for lm, rate in rates.items():
        h = np.empty(t.size, dtype=complex)
        h[0] = 0.0
        np.cumsum(0.5 * (rate[1:] + rate[:-1]) * dt, out=h[1:])
        out[lm] = h
    return out


def memory_modes(times: Any, modes: Mapping[tuple[int, int], Any], ell_max: int = DEFAULT_ELL_MAX,
                 terms: str = "energy-flux") -> dict[tuple[int, int], np.ndarray]:
    """Every memory mode ``h^mem_lm(t)`` of any set of oscillatory modes (docs/physics.md §12).

    Parameters
    ----------
    times : array_like
        Sample times [M], increasing.
    modes : dict
        ``{(l, m): complex array}``: any modes, negative ``m`` included, as ``r h / M`` in LAL's
        convention; no symmetry between ``m`` and ``-m`` is assumed.
    ell_max : int
        Highest memory degree ``l`` (default 4).
    terms : {"energy-flux"}
        The energy-flux term of the balance law (Mitman et al. 2020, Eq. 17b).

    Returns
    -------
    dict
        ``{(l, m): complex ndarray}`` for ``2 <= l <= ell_max``, ``|m| <= l``, zero at ``times[0]``.

    Raises
    ------
    memforecast.errors.InputError
        For unknown terms, ``ell_max < 2``, a key that is not an (l, m), or an array of another
        shape than ``times`` or holding NaN.
    """
    rates = memory_mode_rates(times, modes, ell_max, terms)
    return integrate_rates(times, rates)
