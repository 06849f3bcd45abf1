"""Fast frequency-domain LISA TDI response of a static constellation.

For signals of hours to days the constellation barely moves, so each link
is a linear filter (docs/physics.md §5; Vallisneri 2005, PRD 71, 022001; the link
model of lisagwresponse).  For the link from spacecraft ``s`` to ``r``, with
``n = (x_r - x_s)/L``, propagation direction ``k`` and
``H = xi+ h+ + xix hx`` (``xi+ = (n.u)^2 - (n.v)^2``, ``xix = 2 (n.u)(n.v)``)::

    y_rs(f) = H(f) [exp(-2 pi i f (L + k.x_s)/c) - exp(-2 pi i f k.x_r/c)] / (2 (1 - k.n))
            = H(f) (-i pi f L / c) sinc(pi f L (1 - k.n) / c) exp(-i pi f (L + k.(x_s + x_r)) / c)

(the second form is regular where ``k.n -> 1``).  Michelson and orthogonal
channels, equal arms, ``D = exp(-2 pi i f L / c)``::

    X1 = (1 - D^2) [(y13 + D y31) - (y12 + D y21)],  X2 = X1 (1 - D^4)
    A = (Z - X)/sqrt2,  E = (X - 2Y + Z)/sqrt6,  T = (X + Y + Z)/sqrt3

The factors ``(1 - D^2)`` and ``(1 - D^4)`` are common to signal and noise
and vanish in band; :func:`tdi_transfer` returns the *reduced* transfer
functions without them, to be used with :func:`memforecast.physics.noise.reduced_psd`.
Spacecraft positions are taken relative to the constellation centre: the
centre's delay is a phase common to all channels and cancels in every inner
product.  The sky basis ``k, u, v`` is lisagwresponse's.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..constants import LISA_ARM_LENGTH_M, SPEED_OF_LIGHT
from ..errors import InputError, MissingDependencyError

#: Links as (receiver, emitter), lisagwresponse/pytdi order 12, 23, 31, 13, 32, 21.
LINKS = ((1, 2), (2, 3), (3, 1), (1, 3), (3, 2), (2, 1))
#: The TDI channels, in the order of every array with a channel axis.
CHANNELS = ("A", "E", "T")
#: TDI generations: 1.5 (``X1``) and 2.0 (``X2 = X1 (1 - D^4)``).
TDI_GENERATIONS = ("1.5", "2.0")


def check_channel(channel):
    """Return ``channel`` if it is one of :data:`CHANNELS`, else raise :class:`~memforecast.errors.InputError`."""
    if channel not in CHANNELS:
        raise InputError(f"unknown TDI channel {channel!r}; use one of {', '.join(CHANNELS)}")
    return channel


def check_tdi(tdi):
    """Return the TDI generation as a string of :data:`TDI_GENERATIONS`, else raise :class:`~memforecast.errors.InputError`."""
    tdi = str(tdi)
    if tdi not in TDI_GENERATIONS:
        raise InputError(f"unknown TDI generation {tdi!r}; use '1.5' or '2.0'")
    return tdi


@dataclass(frozen=True)
class Constellation:
    """Spacecraft positions of a static constellation.

    Attributes
    ----------
    positions_m : ndarray, shape (3, 3)
        Positions of spacecraft 1, 2, 3 relative to the constellation centre
        [m], ecliptic (BCRS) axes.
    arm_length_m : float
        Arm length ``L`` used for the TDI delays [m].
    """

    positions_m: np.ndarray
    arm_length_m: float = LISA_ARM_LENGTH_M


def ideal_constellation(arm_length_m=LISA_ARM_LENGTH_M, rotation=0.0):
    """Equilateral triangle in the ecliptic plane (for orientation-free averages)."""
    radius = arm_length_m / math.sqrt(3.0)
    angles = rotation + np.arange(3) * 2.0 * math.pi / 3.0
    positions = np.stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros(3)], axis=-1)
    return Constellation(positions, arm_length_m)


@functools.lru_cache(maxsize=4)
def default_orbits():
    """``lisaorbits.EqualArmlengthOrbits()`` with its defaults (cached): the orbits memforecast uses."""
    try:
        import lisaorbits
    except ImportError as error:
        raise MissingDependencyError(
            "spacecraft positions from orbits need lisaorbits (install memforecast[build]); "
            "grids store the orientation they need, so lookups never do"
        ) from error
    return lisaorbits.EqualArmlengthOrbits()


def constellation_at(t_c, orbits=None):
    """Static constellation frozen at time ``t_c`` from lisaorbits.

    Parameters
    ----------
    t_c : float
        TCB time [s] (lisaorbits' time origin; ``EqualArmlengthOrbits``
        starts at ``t_init = 0``).
    orbits : lisaorbits.Orbits, optional
        Defaults to ``lisaorbits.EqualArmlengthOrbits()`` with its defaults.

    Returns
    -------
    Constellation
    """
    orbits = default_orbits() if orbits is None else orbits
    positions = np.asarray(orbits.compute_position(np.atleast_1d(float(t_c))), dtype=float)[0]
    centre = positions.mean(axis=0)
    arm = float(getattr(orbits, "L", LISA_ARM_LENGTH_M))
    return Constellation(positions - centre, arm)


def sky_basis(ecliptic_longitude, ecliptic_latitude):
    """Propagation direction and polarization basis (lisagwresponse convention).

    ``k = -(cos b cos l, cos b sin l, sin b)``, ``u = (sin l, -cos l, 0)``,
    ``v = (-sin b cos l, -sin b sin l, cos b)``.

    Returns
    -------
    k, u, v : ndarray, shape (..., 3)
    """
    lam = np.asarray(ecliptic_longitude, dtype=float)
    beta = np.asarray(ecliptic_latitude, dtype=float)
    cl, sl, cb, sb = np.cos(lam), np.sin(lam), np.cos(beta), np.sin(beta)
    k = -np.stack([cb * cl, cb * sl, sb], axis=-1)
    u = np.stack([sl, -cl, np.zeros_like(lam)], axis=-1)
    v = np.stack([-sb * cl, -sb * sl, cb], axis=-1)
    return k, u, v


@functools.lru_cache(maxsize=1)
def _icrs_to_ecliptic_matrix():
    """Rotation taking ICRS unit vectors to barycentric mean ecliptic (J2000) ones, from astropy.

    For directions (sources at infinity, no aberration in a barycentric frame) the
    transformation is a fixed rotation: its columns are the images of the ICRS axes.
    """
    import astropy.units as u
    from astropy.coordinates import ICRS, BarycentricMeanEcliptic, CartesianRepresentation

    axes = ICRS(CartesianRepresentation(np.eye(3) * u.one, xyz_axis=0))
    images = axes.transform_to(BarycentricMeanEcliptic()).cartesian.xyz.to_value(u.one)
    return np.asarray(images, dtype=float)


def equatorial_to_ecliptic(ra, dec):
    """ICRS (ra, dec) to barycentric mean ecliptic (lambda, beta) [rad].

    Applies astropy's ICRS -> ``BarycentricMeanEcliptic`` transformation as the
    fixed rotation it is for directions (``_icrs_to_ecliptic_matrix()``);
    a test checks it against astropy's full transform point by point.
    """
    ra = np.asarray(ra, dtype=float)
    dec = np.asarray(dec, dtype=float)
    vector = np.stack([np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.sin(dec)])
    x, y, z = np.tensordot(_icrs_to_ecliptic_matrix(), vector, axes=1)
    lon = np.mod(np.arctan2(y, x), 2.0 * math.pi)
    lat = np.arcsin(np.clip(z, -1.0, 1.0))
    return lon, lat


def link_transfer(f_hz, k, constellation):
    """Reduced link filters ``y_rs / H`` for the six links.

    Parameters
    ----------
    f_hz : ndarray, shape (F,)
    k : ndarray, shape (3,)
        Propagation direction.
    constellation : Constellation

    Returns
    -------
    filters : complex ndarray, shape (6, F)
        ``y_rs(f) / H_rs(f)`` in the order of :data:`LINKS`.
    arm_vectors : ndarray, shape (6, 3)
        Unit vectors ``n`` of the links.
    """
    f = np.asarray(f_hz, dtype=float)
    x = constellation.positions_m
    arm = constellation.arm_length_m
    filters = np.empty((len(LINKS), f.size), dtype=complex)
    arms = np.empty((len(LINKS), 3))
    w = math.pi * f / SPEED_OF_LIGHT
    for i, (r, s) in enumerate(LINKS):
        n = x[r - 1] - x[s - 1]
        n = n / np.linalg.norm(n)
        arms[i] = n
        one_minus_kn = 1.0 - float(np.dot(k, n))
        phase = w * (arm + float(np.dot(k, x[s - 1] + x[r - 1])))
        filters[i] = -1j * w * arm * np.sinc(w * arm * one_minus_kn / math.pi) * np.exp(-1j * phase)
    return filters, arms


def tdi_transfer(f_hz, k, u, v, constellation):
    """Reduced TDI transfer functions ``T_{alpha,p}(f)`` of A, E, T.

    The channel's reduced response to polarizations ``H+(f), Hx(f)`` is
    ``T[alpha, 0] H+ + T[alpha, 1] Hx``; multiply by ``1 - D^2`` (and
    ``1 - D^4`` for TDI 2.0) for the full channel (:func:`full_tdi_factor`).

    Parameters
    ----------
    f_hz : ndarray, shape (F,)
    k, u, v : ndarray, shape (3,)
        From :func:`sky_basis`.
    constellation : Constellation

    Returns
    -------
    complex ndarray, shape (3, 2, F)
    """
    f = np.asarray(f_hz, dtype=float)
    filters, arms = link_transfer(f, k, constellation)
    nu = arms @ u
    nv = arms @ v
    patterns = np.stack([nu**2 - nv**2, 2.0 * nu * nv], axis=-1)  # (6, 2)
    y = filters[:, None, :] * patterns[:, :, None]  # (6 links, 2 patterns, F)
    link = {lk: y[i] for i, lk in enumerate(LINKS)}
    delay = np.exp(-2j * math.pi * f * constellation.arm_length_m / SPEED_OF_LIGHT)
    x_ch = (link[(1, 3)] + delay * link[(3, 1)]) - (link[(1, 2)] + delay * link[(2, 1)])
    y_ch = (link[(2, 1)] + delay * link[(1, 2)]) - (link[(2, 3)] + delay * link[(3, 2)])
    z_ch = (link[(3, 2)] + delay * link[(2, 3)]) - (link[(3, 1)] + delay * link[(1, 3)])
    out = np.empty((3, 2, f.size), dtype=complex)
    out[0] = (z_ch - x_ch) / math.sqrt(2.0)
    out[1] = (x_ch - 2.0 * y_ch + z_ch) / math.sqrt(6.0)
    out[2] = (x_ch + y_ch + z_ch) / math.sqrt(3.0)
    return out


def full_tdi_factor(f_hz, tdi="2.0", arm_length_m=LISA_ARM_LENGTH_M):
    """Common TDI factor ``(1 - D^2)`` [times ``(1 - D^4)`` for TDI 2.0], complex."""
    tdi = check_tdi(tdi)
    delay = np.exp(-2j * math.pi * np.asarray(f_hz, dtype=float) * arm_length_m / SPEED_OF_LIGHT)
    factor = 1.0 - delay**2
    if tdi == "2.0":
        factor = factor * (1.0 - delay**4)
    return factor


def arm_phase(f_hz, arm_length_m=LISA_ARM_LENGTH_M):
    """Return ``x = 2 pi f L / c``, the one-arm light-travel phase."""
    return 2.0 * np.pi * np.asarray(f_hz, dtype=float) * arm_length_m / SPEED_OF_LIGHT


def common_tdi_factor(f_hz, tdi="2.0", arm_length_m=LISA_ARM_LENGTH_M):
    """``|full_tdi_factor|^2``, the factor shared by the signal and noise PSD of every channel.

    ``|1 - D^2|^2 = 4 sin^2 x`` for TDI 1.5, times ``|1 - D^4|^2 = 4 sin^2 2x``
    for TDI 2.0, with ``D = exp(-2 pi i f L / c)`` and ``x = 2 pi f L / c``
    (written in closed form, so that it is exactly zero where it vanishes;
    a test checks it against :func:`full_tdi_factor`).
    """
    tdi = check_tdi(tdi)
    x = arm_phase(f_hz, arm_length_m)
    factor = 4.0 * np.sin(x) ** 2
    if tdi == "2.0":
        factor = factor * 4.0 * np.sin(2.0 * x) ** 2
    return factor


def fibonacci_sky(n):
    """Nearly uniform points on the sphere (ecliptic longitude, latitude)."""
    i = np.arange(n) + 0.5
    latitude = np.arcsin(1.0 - 2.0 * i / n)
    longitude = np.mod(i * math.pi * (3.0 - math.sqrt(5.0)), 2.0 * math.pi)
    return longitude, latitude


@functools.lru_cache(maxsize=8)
def _sky_averaged_table(channel, arm_length_m, n_sky=4096):
    f_table = np.logspace(-6, 1, 561)
    constellation = ideal_constellation(arm_length_m)
    index = CHANNELS.index(channel)
    total = np.zeros(f_table.size)
    for lam, beta in zip(*fibonacci_sky(n_sky)):
        k, u, v = sky_basis(lam, beta)
        transfer = tdi_transfer(f_table, k, u, v, constellation)[index]
        total += 0.5 * (np.abs(transfer[0]) ** 2 + np.abs(transfer[1]) ** 2)
    return np.log(f_table), np.log(total / n_sky)


def sky_averaged_response(f_hz, channel, arm_length_m=LISA_ARM_LENGTH_M, reduced=True, tdi="2.0"):
    """Response of a channel averaged over sky and polarization.

    ``R(f) = < (|T_+|^2 + |T_x|^2) / 2 >_sky``, the factor by which an
    isotropic unpolarised strain PSD appears in the channel.  Computed by
    averaging :func:`tdi_transfer` over 4096 Fibonacci-sphere directions for
    an ideal triangle (the average does not depend on orientation), tabulated
    in log f and interpolated.

    Parameters
    ----------
    f_hz : array_like
        Frequencies in [1e-6, 10] Hz.
    channel : {"A", "E", "T"}
    reduced : bool
        Without the common TDI factor (default), else times :func:`common_tdi_factor`.
    """
    check_channel(channel)
    f = np.asarray(f_hz, dtype=float)
    if np.any(f < 1e-6) or np.any(f > 10.0):
        raise InputError("sky_averaged_response is tabulated for 1e-6 <= f <= 10 Hz only")
    log_f, log_r = _sky_averaged_table(channel, float(arm_length_m))
    out = np.exp(np.interp(np.log(f), log_f, log_r))
    if not reduced:
        out = out * common_tdi_factor(f, tdi, arm_length_m)
    return out
