"""Low-rank factorisation of the static TDI response over the sky (docs/grid.md §2).

With spacecraft positions relative to the constellation centre, the reduced
transfer functions ``T_{alpha,p}(f, k)`` of :mod:`memforecast.physics.response` are
very nearly of low rank as a matrix over (channel, pattern, sky) x frequency:

    T_{alpha,p}(f, k) ~= sum_{n < R} U_{alpha,p,n}(k) V_n(f)

The frequency functions ``V_n`` are the right singular vectors of that matrix
after dividing each frequency by its rms over the sky (so every frequency
counts equally), multiplied back by that rms.  A and E share one basis and
one PSD, hence one Gram table; T has its own.  The sky coefficients
``U(k)`` are exact least-squares projections, tabulated on a longitude x
latitude grid of the *reference* constellation (lisaorbits at t = 0).  At
other times the constellation is a rotation ``R(t)`` of the reference one:
the direction and polarization basis are rotated into the reference frame
and the polarization angle picks up the angle between the rotated and the
canonical basis (``psi_eff = psi + delta``).  The rotation is tabulated over
one orbital period of the (periodic) equal-arm orbits.

This module runs at build time; lookups only read the tables it produces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..physics import response
from ..constants import F_MAX_HZ, F_MIN_HZ

#: Channel groups sharing a frequency basis (and a PSD).
GROUPS = {"AE": (0, 1), "T": (2,)}


@dataclass(frozen=True)
class FrequencyBasis:
    """The SVD frequency bases of the channel groups: what the Gram tables need.

    Attributes
    ----------
    f_hz : ndarray, shape (F0,)
        Log-spaced frequencies of the basis.
    rms : dict of ndarray, shape (F0,)
        Per-group rms of ``|T|`` over sky and pattern at each frequency.
    right : dict of complex ndarray, shape (Rmax, F0)
        Orthonormal right singular vectors; ``V_n(f) = rms(f) right[n, f]``.
    singular_values : dict of ndarray
    """

    f_hz: np.ndarray
    rms: dict
    right: dict
    singular_values: dict = field(default_factory=dict)

    def basis_at(self, group, f_hz, rank):
        """``V_n(f)`` for n < rank at arbitrary in-band frequencies, shape (rank, F).

        Cubic interpolation in log f of the (smooth) tabulated basis.
        """
        from scipy.interpolate import CubicSpline

        f = np.asarray(f_hz, dtype=float)
        values = self.right[group][:rank] * self.rms[group]
        spline = CubicSpline(np.log(self.f_hz), values, axis=1)
        return spline(np.log(f))


@dataclass(frozen=True)
class SkyFactorization:
    """Frequency bases, sky tables and the constellation's rotation, built complete by
    :func:`build_factorization`.

    Attributes
    ----------
    basis : FrequencyBasis
    lon, lat : ndarray
        Table nodes [rad] in the reference constellation's ecliptic frame.
    table : dict of complex ndarray, shape (n_lon, n_lat, n_channels, 2, Rmax)
        ``U_{alpha,p,n}`` at the nodes for the canonical basis of
        :func:`memforecast.physics.response.sky_basis`.
    reference_positions_m : ndarray, shape (3, 3)
    arm_length_m : float
    rotation_times_s : ndarray, shape (N,)
        Samples over one orbital period, starting at 0.
    rotations : ndarray, shape (N, 3, 3)
        ``x(t) - centre(t) = R(t) x_ref``.
    period_s : float
        Orbital period; ``R(t + period) = R(t)``.
    """

    basis: FrequencyBasis
    lon: np.ndarray
    lat: np.ndarray
    table: dict
    reference_positions_m: np.ndarray
    arm_length_m: float
    rotation_times_s: np.ndarray
    rotations: np.ndarray
    period_s: float


def _transfer_over_sky(f_hz, lon, lat, constellation):
    out = np.empty((3, 2, lon.size, f_hz.size), dtype=complex)
    for s in range(lon.size):
        k, u, v = response.sky_basis(lon[s], lat[s])
        out[:, :, s, :] = response.tdi_transfer(f_hz, k, u, v, constellation)
    return out


def compute_basis(constellation, ranks, n_sky=3000, n_f=1000, f_min_hz=F_MIN_HZ, f_max_hz=F_MAX_HZ):
    """SVD frequency bases for the channel groups.

    Parameters
    ----------
    constellation : memforecast.physics.response.Constellation
        The reference constellation.
    ranks : dict
        Largest rank kept per group, e.g. ``{"AE": 6, "T": 4}``.
    n_sky, n_f : int
        Fibonacci sky samples and log-spaced frequencies of the SVD.

    Returns
    -------
    FrequencyBasis
    """
    f = np.geomspace(0.98 * f_min_hz, 1.02 * f_max_hz, n_f)
    lon, lat = response.fibonacci_sky(n_sky)
    transfer = _transfer_over_sky(f, lon, lat, constellation)
    rms, right, values = {}, {}, {}
    for group, channels in GROUPS.items():
        matrix = transfer[list(channels)].reshape(-1, f.size)
        scale = np.sqrt(np.mean(np.abs(matrix) ** 2, axis=0))
        _, s, vh = np.linalg.svd(matrix / scale, full_matrices=False)
        rank = int(ranks[group])
        # fix each vector's arbitrary phase: real and positive at the lowest frequency
        phase = np.exp(-1j * np.angle(vh[:rank, :1]))
        rms[group], right[group], values[group] = scale, vh[:rank] * phase, s
    return FrequencyBasis(f, rms, right, values)


def project(basis, group, lon, lat, constellation):
    """Sky coefficients ``U_{alpha,p,n}`` by least squares, shape (n, channels, 2, R)."""
    lon = np.atleast_1d(lon)
    lat = np.atleast_1d(lat)
    transfer = _transfer_over_sky(basis.f_hz, lon, lat, constellation)
    channels = list(GROUPS[group])
    normalised = transfer[channels] / basis.rms[group]  # (c, 2, n, F0)
    coeff = np.einsum("cpsf,rf->scpr", normalised, np.conj(basis.right[group]))
    return coeff


def sky_tables(basis, constellation, n_lon=96, n_lat=49):
    """Sky coefficients on a (longitude, latitude) grid (poles included): ``lon, lat, {group: table}``."""
    lon = np.linspace(0.0, 2.0 * math.pi, n_lon, endpoint=False)
    lat = np.linspace(-0.5 * math.pi, 0.5 * math.pi, n_lat)
    grid_lon, grid_lat = np.meshgrid(lon, lat, indexing="ij")
    tables = {}
    for group in GROUPS:
        coeff = project(basis, group, grid_lon.ravel(), grid_lat.ravel(), constellation)
        tables[group] = coeff.reshape(n_lon, n_lat, *coeff.shape[1:])
    return lon, lat, tables


def rigid_rotation(reference, current):
    """Rotation ``R`` minimising ``|current - R reference|`` (Kabsch), both centred (3, 3)."""
    h = reference.T @ current
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


def rotation_table(reference, orbits=None, n_samples=4096):
    """``R(t)`` over one orbital period of equal-arm orbits (from lisaorbits), relative to the centred
    ``reference`` positions (3, 3): ``times, rotations, period``."""
    if orbits is None:
        orbits = response.default_orbits()
    period = 2.0 * math.pi / float(orbits.n)
    times = np.linspace(0.0, period, n_samples, endpoint=False)
    positions = np.asarray(orbits.compute_position(times), dtype=float)  # (N, 3, 3)
    rotations = np.empty((n_samples, 3, 3))
    for i in range(n_samples):
        current = positions[i] - positions[i].mean(axis=0)
        rotations[i] = rigid_rotation(reference, current)
    return times, rotations, period


def build_factorization(ranks, orbits=None, n_sky=3000, n_f=1000, n_lon=96, n_lat=49, n_rotation=4096,
                        f_min_hz=F_MIN_HZ, f_max_hz=F_MAX_HZ):
    """Bases, sky tables and rotation table for a grid, from lisaorbits at t = 0."""
    constellation = response.constellation_at(0.0, orbits)
    basis = compute_basis(constellation, ranks, n_sky, n_f, f_min_hz, f_max_hz)
    lon, lat, tables = sky_tables(basis, constellation, n_lon, n_lat)
    times, rotations, period = rotation_table(constellation.positions_m, orbits, n_rotation)
    return SkyFactorization(basis=basis, lon=lon, lat=lat, table=tables,
                            reference_positions_m=constellation.positions_m.copy(),
                            arm_length_m=constellation.arm_length_m, rotation_times_s=times, rotations=rotations,
                            period_s=period)
