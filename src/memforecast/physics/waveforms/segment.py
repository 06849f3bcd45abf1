"""Shared waveform conditioning: peak alignment, the 10-cycle segment, Planck taper.

Every backend returns modes sampled uniformly in time [M] with ``t = 0`` at
the peak of ``|h22|``, cut to the paper's segment (docs/conventions.md §7): from
``n_cycles`` cycles of the (2,2) mode before its peak to the end of the
ringdown, Planck-tapered over one (2,2) cycle at the start.
"""

from __future__ import annotations

import math

import numpy as np

from ...constants import MSUN_S
from ...errors import InputError

#: Longest time a signal may spend in band for the static-constellation response [s].
#: The constellation turns by 2 pi per year, i.e. by about 1 degree per day.
MAX_STATIC_DURATION_S = 3.0 * 86400.0

#: Cycles of the (2,2) mode kept before its peak in the paper's segment.
PAPER_N_CYCLES = 10


def peak_time(times, h22):
    """Time of the maximum of ``|h22|``, refined by a parabola through 3 samples.

    Parameters
    ----------
    times : ndarray
        Uniform sample times.
    h22 : complex ndarray
        The (2,2) mode.

    Returns
    -------
    float
    """
    amplitude = np.abs(h22)
    i = int(np.argmax(amplitude))
    if i == 0 or i == len(amplitude) - 1:
        return float(times[i])
    a_m, a_0, a_p = amplitude[i - 1], amplitude[i], amplitude[i + 1]
    denominator = a_m - 2.0 * a_0 + a_p
    shift = 0.0 if denominator == 0 else 0.5 * (a_m - a_p) / denominator
    return float(times[i] + shift * (times[i + 1] - times[i]))


def _phase_from_peak(times, h22):
    """``|phi22(t) - phi22(0)|`` for the samples up to the peak, with ``phi22(0)`` interpolated.

    The (2,2) phase at the peak (t = 0, between two samples) is linearly
    interpolated on the unwrapped phase (``np.interp``), so that the reference
    of the cycle count moves smoothly with the parameters instead of jumping
    by a sample (dt) when the peak crosses one.

    Returns
    -------
    before : ndarray
        The distances in phase [rad] of the samples ``times <= 0`` from the peak.
    """
    phase = np.unwrap(np.angle(h22))
    phase_at_peak = float(np.interp(0.0, times, phase))
    n_before = int(np.searchsorted(times, 0.0, side="right"))
    return np.abs(phase[:n_before] - phase_at_peak)


def cycles_before_peak(times, h22):
    """Number of (2,2) cycles between ``times[0]`` and the peak (t = 0)."""
    return float(_phase_from_peak(times, h22)[0]) / (2.0 * math.pi)


def segment_start(times, h22, n_cycles):
    """Time ``n_cycles`` cycles of the (2,2) mode before its peak (t = 0).

    Raises
    ------
    InputError
        If the waveform holds fewer cycles than asked for.
    """
    before = _phase_from_peak(times, h22)
    target = 2.0 * math.pi * n_cycles
    if before[0] < target:
        raise InputError(
            f"the waveform holds only {before[0] / (2 * math.pi):.2f} cycles of (2,2) before its peak, "
            f"fewer than n_cycles={n_cycles}; start it at a lower frequency"
        )
    # |phase difference| decreases monotonically towards the peak.
    j = int(np.nonzero(before >= target)[0][-1])
    frac = (before[j] - target) / (before[j] - before[j + 1])
    return float(times[j] + frac * (times[j + 1] - times[j]))


def planck_taper(times, t_start, t_rise):
    """Planck-taper window rising from 0 at ``t_start`` to 1 at ``t_start + t_rise``.

    McKechan, Robinson & Sathyaprakash (2010), CQG 27, 084020, Eq. (7)::

        w = 1 / (exp(z) + 1),   z = t_rise / (t - t1) + t_rise / (t - t2)

    Parameters
    ----------
    times : ndarray
    t_start, t_rise : float
        Start and length of the rise (same unit as ``times``).

    Returns
    -------
    ndarray
        Window in [0, 1].
    """
    t = np.asarray(times, dtype=float)
    window = np.ones_like(t)
    t1, t2 = t_start, t_start + t_rise
    window[t <= t1] = 0.0
    inside = (t > t1) & (t < t2)
    ti = t[inside]
    with np.errstate(over="ignore"):
        z = t_rise / (ti - t1) + t_rise / (ti - t2)
        window[inside] = 1.0 / (np.exp(z) + 1.0)
    return window


def gap_window(times, gaps, taper):
    """Window that is 0 inside each gap and 1 away from them, Planck-tapered outside each gap.

    The data stop at a gap's start and resume at its end, so the tapers lie outside the gap:
    the window falls from 1 at ``start - taper`` to 0 at ``start`` and rises from 0 at ``end``
    to 1 at ``end + taper`` (the Planck taper of :func:`planck_taper`; docs/gaps.md §3).

    Parameters
    ----------
    times : ndarray
    gaps : sequence of (start, end)
        Gap intervals, ``start < end`` (same unit as ``times``).
    taper : float
        Length of each edge's taper (>= 0; 0 cuts sharply).

    Returns
    -------
    ndarray
        Window in [0, 1], the product of one factor per gap.
    """
    t = np.asarray(times, dtype=float)
    window = np.ones_like(t)
    for start, end in gaps:
        start, end = float(start), float(end)
        if not end > start:
            raise InputError(f"a gap must end after it starts, got ({start!r}, {end!r}): give (start, end)")
        if taper > 0:
            factor = np.where(t <= start, planck_taper(-t, -start, taper), planck_taper(t, end, taper))
        else:
            factor = ((t < start) | (t > end)).astype(float)
        window *= factor
    return window


def orbital_phase(times, h22):
    """Orbital phase from the (2,2) mode, continuous in time, and its value at t = 0.

    With ``h22 ~ -|h22| exp(-2 i Phi)`` (LAL's leading-order sign) the orbital
    phase is ``Phi = -arg(-h22) / 2`` up to a multiple of pi, unwrapped in time.

    Returns
    -------
    phi : ndarray
        ``Phi(t) - Phi(0)``.
    alpha : float
        ``Phi(0)``, the model's own orbital phase at the peak.
    """
    raw = -0.5 * np.unwrap(np.angle(-np.asarray(h22)))
    phi = raw - float(np.interp(0.0, times, raw))
    return phi, float(raw[0] - phi[0])


def odd_mode_amplitudes(q, chi1z, chi2z, v):
    """Leading post-Newtonian real amplitudes of the (3,3) and (2,1) modes, up to positive factors.

    With ``delta = (q - 1)/(q + 1)``, ``chi_s = (chi1z + chi2z)/2``, ``chi_a = (chi1z - chi2z)/2``
    and ``v = (M omega)^(1/3)`` (the leading spin-orbit term of the (2,1) mode: Kidder 1995, Arun et
    al. 2009 PRD 79 104023; in the factorised EOB modes, Pan et al. 2011,
    ``f21 = -3/2 v (chi_a + delta chi_s) / delta``):

        h33 ~ +delta (...),      h21 ~ +[delta - (3/2) v (chi_a + delta chi_s)] (...)          (S1)

    once ``exp(-i m Phi)`` is divided out, in LAL's convention.  The (2,1) amplitude changes sign
    where the spin term wins (unequal spins near q = 1, e.g. chi1z > chi2z); (3,3) vanishes at q = 1.

    Returns
    -------
    dict
        ``{(3, 3): a33, (2, 1): a21}``.
    """
    delta = (q - 1.0) / (q + 1.0)
    chi_s, chi_a = 0.5 * (chi1z + chi2z), 0.5 * (chi1z - chi2z)
    return {(3, 3): delta, (2, 1): delta - 1.5 * v * (chi_a + delta * chi_s)}


def _orbital_branch_flip(times, modes, phi, binary):
    """Whether the odd-m modes sit on the other branch of ``Phi`` (mod pi).

    The (2,2) mode fixes the orbital phase only up to pi; the odd-m modes change sign with that
    half turn.  In the early inspiral, once ``exp(i m Phi)`` is divided out, the measured (3,3)
    and (2,1) coefficients ``c_m`` must have the signs of their post-Newtonian amplitudes ``a_m``
    (:func:`odd_mode_amplitudes`, Eq. S1).  The branch is flipped when
    ``sum_m Re(c_m) a_m < 0``: each term is ~``a_m^2`` on the right branch, so a mode whose
    amplitude passes through zero (the (2,1) for unequal spins near q = 1) fades out of the sum
    instead of flipping the convention.  (Before 2026-12-17 the stronger of the two modes was
    required to be positive, which flipped the odd modes of half a q-spin plane: between
    q = 1.10 and 1.15 at chi = (0.12, -0.87) the (2,1)-(2,2) correlation jumped from -0.74 to
    +0.73.)  SEOBNRv5HM's early (2,1) follows the sign of S1 at all 96 points of
    q in {1.05 ... 10} x chi1z, chi2z in {-0.9 ... 0.9} (tests/test_waveforms.py).
    """
    early = slice(0, max(2, len(times) // 20))
    omega = np.abs(np.gradient(phi[early], times[early]))
    v = float(np.mean(omega)) ** (1.0 / 3.0)
    predicted = odd_mode_amplitudes(*binary, v)
    score = 0.0
    for lm, amplitude in predicted.items():
        if lm in modes:
            c = np.mean(np.asarray(modes[lm])[early] * np.exp(1j * lm[1] * phi[early]))
            score += c.real * amplitude
    return score < 0


def align_and_cut(times, modes, binary, n_cycles=PAPER_N_CYCLES):
    """Put t = 0 at the peak of ``|h22|``, orbital phase 0 there, keep ``n_cycles`` before it.

    The source frame is rotated about the orbital axis, ``h_lm -> h_lm
    exp(i m alpha)`` with ``alpha`` the orbital phase at the peak
    (:func:`orbital_phase`, with the odd-m modes deciding its branch mod pi,
    ``_orbital_branch_flip()``), so that ``phi_ref`` is the same angle for
    every backend and every parameter: the observer's azimuth ``pi/2 - phi_ref``
    is measured from the binary's orbital phase at the peak.

    Parameters
    ----------
    times : ndarray
        Uniform sample times [M].
    modes : dict
        ``{(l, m): complex ndarray}``.
    binary : tuple
        ``(q, chi1z, chi2z)``: the odd modes' expected signs decide the orbital branch.
    n_cycles : float or None
        Cycles of (2,2) kept before the peak; None keeps the whole inspiral.

    Returns
    -------
    times, modes, taper_start, taper_length
        The cut samples, and the window of the first (2,2) cycle, so that the
        same window can be applied to the memory rate (docs/conventions.md §7).
    """
    times = np.asarray(times, dtype=float) - peak_time(times, modes[(2, 2)])
    phi, alpha = orbital_phase(times, modes[(2, 2)])
    # rotate so that Phi(0) = 0: h_lm exp(i m alpha); then fix the branch mod pi
    modes = {(l, m): np.asarray(h) * np.exp(1j * m * alpha) for (l, m), h in modes.items()}
    if _orbital_branch_flip(times, modes, phi, binary):
        modes = {(l, m): h * (-1.0) ** m for (l, m), h in modes.items()}
    h22 = modes[(2, 2)]
    t_start = times[0] if n_cycles is None else segment_start(times, h22, n_cycles)
    keep = times >= t_start - (times[1] - times[0])
    times = times[keep]
    modes = {lm: np.asarray(h)[keep] for lm, h in modes.items()}
    h22 = modes[(2, 2)]
    phase = np.unwrap(np.angle(h22))
    omega_start = abs(phase[1] - phase[0]) / (times[1] - times[0])
    taper_length = 2.0 * math.pi / omega_start
    return times, modes, float(max(t_start, times[0])), float(taper_length)


def chirp_time_s(mass_msun, q, f22_hz):
    """Leading-order (Newtonian) time from a (2,2) frequency to merger [s].

    ``tau = 5/256 M eta^(-1) (pi M f)^(-8/3)`` (Peters 1964; e.g. Maggiore
    2008, Eq. 4.21) with ``M`` in seconds.
    """
    eta = q / (1.0 + q) ** 2
    m_s = mass_msun * MSUN_S
    return 5.0 / 256.0 * m_s / eta * (math.pi * m_s * f22_hz) ** (-8.0 / 3.0)


def check_static_duration(mass_msun, q, f_start_hz, limit_s=MAX_STATIC_DURATION_S):
    """Refuse a long inspiral that the static-constellation response cannot treat.

    Raises
    ------
    InputError
        If the signal would stay in band for longer than ``limit_s``.
    """
    duration = chirp_time_s(mass_msun, q, f_start_hz)
    if duration > limit_s:
        raise InputError(
            f"a signal starting at f_start_hz={f_start_hz:g} for M={mass_msun:g} Msun, q={q:g} lasts "
            f"{duration / 86400:.1f} days before merger, longer than the {limit_s / 86400:.1f} days the "
            "static-constellation response allows; raise f_start_hz or use the paper's 10-cycle segment"
        )
    return duration
