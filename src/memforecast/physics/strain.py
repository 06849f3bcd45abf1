"""From modes (and memory) to the polarizations h+, hx.

Convention (LAL, pyseobnr and gwsurrogate; docs/conventions.md §5)::

    h+ - i hx = (1/d_L) sum_{l,m} -2Y_lm(iota, pi/2 - phi_ref) h_lm(t)

The observer sits at azimuth ``pi/2 - phi_ref`` in the source frame, as in
``lalsimulation.SimInspiralChooseTDWaveform`` and
``pyseobnr.generate_waveform.GenerateWaveform``: ``phi_ref`` here means what
it means there.  For non-precessing binaries ``h_{l,-m} = (-1)^l conj(h_lm)``,
so only m > 0 modes are stored; a mode set holding any ``m <= 0`` (the precessing models') is
complete, and every mode enters with its own ``-2Y_lm``, no symmetry assumed.  The memory ``h20`` is real, and
``-2Y_20 = (1/4) sqrt(15/(2 pi)) sin^2 iota`` is real, so it enters h+ only.
The polarization angle rotates the pair::

    h+ -> h+ cos 2psi - hx sin 2psi,     hx -> hx cos 2psi + h+ sin 2psi
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError


def spin_weighted_harmonic(s, l, m, theta, phi):
    """Spin-weighted spherical harmonic ``_sY_lm(theta, phi)``.

    Goldberg et al. (1967), J. Math. Phys. 8, 2155, Eq. (3.1), the convention
    of LAL's ``XLALSpinWeightedSphericalHarmonic``, written with
    ``sin^(2l-k)(theta/2) cos^k(theta/2)`` in place of
    ``sin^(2l)(theta/2) cot^k(theta/2)`` so that the poles are regular.

    Parameters
    ----------
    s, l, m : int
        Spin weight, degree (``l >= |s|``) and order (``|m| <= l``).
    theta, phi : array_like
        Polar and azimuthal angles [rad].

    Returns
    -------
    complex ndarray
    """
    if l < abs(s) or abs(m) > l:
        raise InputError(f"no spin-weighted harmonic with s={s}, l={l}, m={m}: need l >= |s| and |m| <= l")
    theta = np.asarray(theta, dtype=float)
    half_sin = np.sin(0.5 * theta)
    half_cos = np.cos(0.5 * theta)
    f = math.factorial
    norm = (-1) ** m * math.sqrt(f(l + m) * f(l - m) * (2 * l + 1) / (4.0 * math.pi * f(l + s) * f(l - s)))
    total = np.zeros(np.broadcast(theta, phi).shape)
    for r in range(0, l - s + 1):
        k = r + s - m
        if k < 0 or k > l + s:
            continue
        power = 2 * r + s - m
        total = total + (
            math.comb(l - s, r)
            * math.comb(l + s, k)
            * (-1) ** (l - r - s)
            * half_cos**power
            * half_sin ** (2 * l - power)
        )
    return norm * total * np.exp(1j * m * np.asarray(phi, dtype=float))


def mode_coefficients(modes, inclination, phase):
    """Coefficients ``-2Y_lm`` and ``-2Y_{l,-m}`` of each stored mode.

    Parameters
    ----------
    modes : iterable of (l, m)
        Modes with m > 0.
    inclination, phase : float
        ``iota`` and ``phi_ref`` [rad]; the observer is at azimuth ``pi/2 - phi_ref``.

    Returns
    -------
    dict
        ``{(l, m): (Y_lm, Y_l-m)}`` complex numbers.
    """
    azimuth = 0.5 * math.pi - phase
    return {
        (l, m): (
            complex(spin_weighted_harmonic(-2, l, m, inclination, azimuth)),
            complex(spin_weighted_harmonic(-2, l, -m, inclination, azimuth)),
        )
        for (l, m) in modes
    }


def memory_coefficient(inclination):
    r""":math:`{}_{-2}Y_{20}(\iota) = \frac{1}{4} \sqrt{15/(2\pi)} \sin^2 \iota`: how h20 enters h+."""
    return 0.25 * math.sqrt(15.0 / (2.0 * math.pi)) * math.sin(inclination) ** 2


def rotate_polarization(h_plus, h_cross, psi):
    """Rotate (h+, hx) by the polarization angle ``psi`` (docs/conventions.md §6)."""
    c, s = math.cos(2.0 * psi), math.sin(2.0 * psi)
    return h_plus * c - h_cross * s, h_cross * c + h_plus * s


def is_complete(modes):
    """Whether a mode set is complete (holds some ``m <= 0``: every mode given, none by symmetry)."""
    return any(m <= 0 for (_, m) in modes)


def complete_modes(modes):
    """The mode set with every ``m``: as given if complete (:func:`is_complete`), else with the ``m < 0`` partners
    of the m > 0 modes of an aligned-spin binary, ``h_{l,-m} = (-1)^l conj(h_lm)``."""
    if is_complete(modes):
        return dict(modes)
    out = dict(modes)
    for (l, m), h in modes.items():
        out[(l, -m)] = (-1) ** l * np.conj(np.asarray(h))
    return out


def complex_strain(modes, inclination, phase):
    """``sum_lm -2Y_lm(iota, pi/2 - phi_ref) h_lm`` over a complete mode set (``h+ - i hx``; docs/physics.md §2)."""
    azimuth = 0.5 * math.pi - phase
    total = 0.0
    for (l, m), h in modes.items():
        total = total + complex(spin_weighted_harmonic(-2, l, m, inclination, azimuth)) * np.asarray(h)
    return np.asarray(total)


def polarizations(modes, inclination, phase, psi=0.0, memory=None):
    """Polarizations from the modes and, optionally, the (2,0) memory.

    Parameters
    ----------
    modes : dict
        ``{(l, m): complex ndarray}`` (LAL convention): m > 0, the partners by symmetry, or a complete set
        (:func:`is_complete`), each mode with its own harmonic.
    inclination, phase, psi : float
        ``iota``, ``phi_ref`` and the polarization angle [rad].
    memory : ndarray, optional
        Real ``h20`` on the same samples; added to h+ with ``-2Y_20``.

    Returns
    -------
    h_plus, h_cross : ndarray
        In the units of the modes (multiply by ``M / d_L`` for strain).
    """
    if is_complete(modes):
        strain = complex_strain(modes, inclination, phase)
    else:
        strain = 0.0
        for (l, m), (y_pos, y_neg) in mode_coefficients(modes, inclination, phase).items():
            h = np.asarray(modes[(l, m)])
            strain = strain + y_pos * h + y_neg * (-1) ** l * np.conj(h)
        strain = np.asarray(strain)
    h_plus = strain.real.copy()
    h_cross = -strain.imag
    if memory is not None:
        h_plus = h_plus + memory_coefficient(inclination) * np.asarray(memory, dtype=float)
    return rotate_polarization(h_plus, h_cross, psi)
