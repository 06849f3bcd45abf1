"""numba kernels of the grid lookup: intrinsic interpolation and angle contraction.

Plain floats and arrays only (units are handled by :mod:`memforecast.grid.interp`).
Compiled once and cached on disk (``cache=True``).  The two stages run on all
threads numba is allowed (``NUMBA_NUM_THREADS``, :func:`memforecast.grid.set_threads`);
every event and every draw is computed by one thread in a fixed order, so the
results do not depend on the number of threads.

The lookup tables travel as two named tuples, :class:`IntrinsicTables` (stage 1)
and :class:`ExtrinsicTables` (stage 2, with one :class:`GroupTables` per channel
group: A/E and T run through the same code).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from .jit import NOALIAS, TILE, fma, prefer_wide_vectors, transpose_tile
from .layout import packed_row_start

#: Draws of one event contracted together: their coefficient vectors form the columns of
#: one (D, n_channels * DRAW_BLOCK) matrix that every packed Gram entry multiplies.
DRAW_BLOCK = 32
#: Columns of the A/E and T coefficient matrices: channel ``c`` of draw ``b`` is column
#: ``c * DRAW_BLOCK + b``. The forms always contract every column (a partial block's last columns
#: hold an earlier block's numbers and are not read back), so that numba compiles them for a
#: fixed, known width (:func:`hermitian_forms` takes it as a literal).
AE_COLUMNS = 2 * DRAW_BLOCK
T_COLUMNS = DRAW_BLOCK


class IntrinsicTables(NamedTuple):
    """What stage 1 reads: the axes' interpolation coordinates and the packed tables.

    ``table_ae``, ``table_t`` have shape (n_q, n_c1, n_c2, n_mass, P) (packed, normalised
    Gram matrices), ``log_norm`` (n_q, n_c1, n_c2, n_mass, n_modes); ``pair_*[k]`` is
    the mode pair (a, b) of packed entry k; ``cubic_norm[j]`` is 1 where mode j's log power
    is interpolated cubically along every axis (see :func:`prepare_events`), 0 where only in mass.
    """

    ax_mass: np.ndarray
    ax_q: np.ndarray
    ax_c1: np.ndarray
    ax_c2: np.ndarray
    table_ae: np.ndarray
    table_t: np.ndarray
    log_norm: np.ndarray
    pair_ae: np.ndarray
    pair_t: np.ndarray
    cubic_norm: np.ndarray


class GroupTables(NamedTuple):
    """One channel group's slots and where its sky coefficients sit in the flattened sky table.

    Slot ``s`` is mode ``slot_mode[s]`` times sky basis function ``slot_rank[s]``; the
    coefficient of (channel c, pattern p, rank r) is at ``sky_offset + (2 c + p) rank + r``.
    Slots from ``memory_start`` on are the memory's.
    """

    slot_mode: np.ndarray
    slot_rank: np.ndarray
    sky_offset: int
    rank: int
    n_channels: int
    memory_start: int


class ExtrinsicTables(NamedTuple):
    """What stage 2 reads: harmonics over inclination, the sky table, the constellation's rotation."""

    mode_m: np.ndarray
    iota_axis: np.ndarray
    harm_p: np.ndarray
    harm_x: np.ndarray
    sky_re: np.ndarray
    sky_im: np.ndarray
    sky_rows: np.ndarray
    dlon: float
    lat0: float
    dlat: float
    rot_times: np.ndarray
    rotations: np.ndarray
    period: float
    ae: GroupTables
    t: GroupTables


@numba.njit(cache=True)
def _locate(axis, value):
    """Cell index and fraction of ``value`` on an increasing axis; -1 outside."""
    n = axis.size
    if not (value >= axis[0] and value <= axis[n - 1]):
        return -1, 0.0
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if axis[mid] <= value:
            lo = mid
        else:
            hi = mid
    width = axis[lo + 1] - axis[lo]
    return lo, (value - axis[lo]) / width


@numba.njit(cache=True)
def _cubic_weights(axis, i, x, out_index, out_weight):
    """Lagrange weights of the (up to) 4 nodes around cell ``i`` for ``x``; returns their number."""
    n = axis.size
    lo = i - 1 if i >= 1 else 0
    hi = i + 2 if i + 2 <= n - 1 else n - 1
    count = hi - lo + 1
    for a in range(count):
        w = 1.0
        xa = axis[lo + a]
        for b in range(count):
            if b != a:
                xb = axis[lo + b]
                w *= (x - xb) / (xa - xb)
        out_index[a] = lo + a
        out_weight[a] = w
    return count


@numba.njit(cache=True)
def _status(tables, log_mass, log_q, chi1, chi2):
    """0 inside the grid, else 1 + the first axis (0 mass, 1 q, 2 chi1, 3 chi2) outside; and the cells."""
    im, fm = _locate(tables.ax_mass, log_mass)
    iq, fq = _locate(tables.ax_q, log_q)
    i1, f1 = _locate(tables.ax_c1, chi1)
    i2, f2 = _locate(tables.ax_c2, chi2)
    bad = 0
    if im < 0:
        bad = 1
    elif iq < 0:
        bad = 2
    elif i1 < 0:
        bad = 3
    elif i2 < 0:
        bad = 4
    return bad, im, fm, iq, fq, i1, f1, i2, f2


@numba.njit(cache=True, nogil=True)
def grid_status(tables, log_mass, log_q, chi1, chi2, status, first, last):
    """``status[i]`` of events ``first <= i < last`` (see :func:`prepare_events`) without interpolating."""
    for e in range(first, last):
        status[e] = _status(tables, log_mass[e], log_q[e], chi1[e], chi2[e])[0]


@numba.njit(cache=True, nogil=True)
def prepare_events(tables, log_mass, log_q, chi1, chi2, out_ae, out_t, status, first, last):
    """Interpolate the packed Gram tables for each event, then restore each mode's power.

    The normalised matrices are interpolated with a 4-node Lagrange cubic
    (:func:`_cubic_weights`) along (ln q, u1, u2), a tensor product of up to
    4^3 nodes, and linearly in log10 M (docs/grid.md §6).  A cubic, unlike the
    multilinear weights, can leave a matrix slightly indefinite where it is
    nearly singular; a quadratic form that comes out below zero there (an
    SNR^2 of rounding size) is taken as 0 by the contraction, never a NaN.
    The per-mode log powers ``log_norm`` are interpolated with a cubic (4-node Lagrange,
    :func:`_cubic_weights`) in log10 M, where they rise steeply as the signal
    enters the band; those of the modes flagged in ``tables.cubic_norm`` (the
    memory and the even-m modes, which never vanish) with a 4-node Lagrange
    cubic along (ln q, u1, u2) too (a tensor product of up to 4^4 nodes),
    the others (odd m, which vanish at q = 1 with equal spins, where the log
    power has no smooth extension) multilinearly along those three axes
    (docs/grid.md §6).  Entry ``k`` of a packed matrix then gets
    ``sqrt(N_a N_b)`` for its pair of modes ``pair[k] = (a, b)``.
    Sums run in float64 in a fixed order; the outputs ``out_ae``, ``out_t``
    (packed, any float dtype) are rounded once.  ``status[i]`` is 0 inside the
    grid, else 1 + the first axis (0 mass, 1 q, 2 chi1, 3 chi2) on which the
    event lies outside; its outputs are NaN.  Runs over events ``first <= i < last``
    without the GIL (threads take disjoint ranges).
    """
    prefer_wide_vectors()
    _prepare_range(tables, log_mass, log_q, chi1, chi2, out_ae, out_t, status, first, last, 0)


@numba.njit(cache=True, **NOALIAS)
def _prepare_range(tables, log_mass, log_q, chi1, chi2, out_ae, out_t, status, first, last, out_first):
    """:func:`prepare_events` of events ``first <= e < last``, event ``e`` into row ``e - out_first`` of the outputs."""
    prefer_wide_vectors()
    table_ae, table_t, log_norm = tables.table_ae, tables.table_t, tables.log_norm
    pair_ae, pair_t = tables.pair_ae, tables.pair_t
    p_ae = table_ae.shape[4]
    p_t = table_t.shape[4]
    n_modes = log_norm.shape[4]
    norm = np.empty(n_modes)
    amplitude = np.empty(n_modes)
    mass_index = np.empty(4, dtype=np.int64)
    mass_weight = np.empty(4)
    q_index = np.empty(4, dtype=np.int64)
    q_weight = np.empty(4)
    c1_index = np.empty(4, dtype=np.int64)
    c1_weight = np.empty(4)
    c2_index = np.empty(4, dtype=np.int64)
    c2_weight = np.empty(4)
    cubic_norm = tables.cubic_norm
    dst_ae = np.empty(p_ae)
    dst_t = np.empty(p_t)
    for e in range(first, last):
        bad, im, fm, iq, fq, i1, f1, i2, f2 = _status(tables, log_mass[e], log_q[e], chi1[e], chi2[e])
        status[e] = bad
        row = e - out_first
        if bad:
            out_ae[row, :] = np.nan
            out_t[row, :] = np.nan
            continue
        dst_ae[:] = 0.0
        dst_t[:] = 0.0
        norm[:] = 0.0
        n_mass = _cubic_weights(tables.ax_mass, im, log_mass[e], mass_index, mass_weight)
        n_q = _cubic_weights(tables.ax_q, iq, log_q[e], q_index, q_weight)
        n_c1 = _cubic_weights(tables.ax_c1, i1, chi1[e], c1_index, c1_weight)
        n_c2 = _cubic_weights(tables.ax_c2, i2, chi2[e], c2_index, c2_weight)
        for tq in range(n_q):
            for t1 in range(n_c1):
                for t2 in range(n_c2):
                    w3 = q_weight[tq] * c1_weight[t1] * c2_weight[t2]
                    a, b, c = q_index[tq], c1_index[t1], c2_index[t2]
                    for t in range(n_mass):
                        wm = w3 * mass_weight[t]
                        for j in range(n_modes):
                            if cubic_norm[j]:
                                norm[j] += wm * log_norm[a, b, c, mass_index[t], j]
                    # the normalised matrices: the same cubic along (ln q, u1, u2), linear in mass
                    for dm in range(2):
                        wl = w3 * (fm if dm else 1.0 - fm)
                        if wl == 0.0:
                            continue
                        d = im + dm
                        src_ae = table_ae[a, b, c, d]
                        src_t = table_t[a, b, c, d]
                        for k in range(p_ae):
                            dst_ae[k] += wl * src_ae[k]
                        for k in range(p_t):
                            dst_t[k] += wl * src_t[k]
        for corner in range(8):
            dq = (corner >> 0) & 1
            d1 = (corner >> 1) & 1
            d2 = (corner >> 2) & 1
            w = (fq if dq else 1.0 - fq) * (f1 if d1 else 1.0 - f1) * (f2 if d2 else 1.0 - f2)
            if w == 0.0:
                continue
            a, b, c = iq + dq, i1 + d1, i2 + d2
            for t in range(n_mass):
                wm = w * mass_weight[t]
                for j in range(n_modes):
                    if not cubic_norm[j]:
                        norm[j] += wm * log_norm[a, b, c, mass_index[t], j]
        for j in range(n_modes):
            amplitude[j] = math.exp(0.5 * norm[j])
        for k in range(p_ae):
            out_ae[row, k] = dst_ae[k] * (amplitude[pair_ae[k, 0]] * amplitude[pair_ae[k, 1]])
        for k in range(p_t):
            out_t[row, k] = dst_t[k] * (amplitude[pair_t[k, 0]] * amplitude[pair_t[k, 1]])


# -- stage 2, vectorised over the draws of a block ---------------------------------------------
# Each helper below fills structure-of-arrays scratch (one column per draw of the block), with
# plain arithmetic in its inner loop so that it vectorises over draws: the sines, cosines and
# arctangents are polynomial (no libm calls), accurate to a few 1e-16.

_TWO_OVER_PI = 0.6366197723675814
_PIO2_HI = 1.5707963267341256  # pi/2 split so that k * _PIO2_HI is exact for |k| < 2**20 (fdlibm)
_PIO2_LO = 6.077100506506192e-11
_TAN_PI_12 = 0.2679491924311227
_SQRT3 = 1.7320508075688772


@numba.njit(cache=True, inline="always", error_model="numpy")
def _sincos(x):
    """``(sin x, cos x)``: reduction by pi/2 (Cody-Waite), Taylor polynomials on |r| <= pi/4 (error < 1e-16)."""
    k = math.floor(x * _TWO_OVER_PI + 0.5)
    r = (x - k * _PIO2_HI) - k * _PIO2_LO
    r2 = r * r
    s = r + r * r2 * (-1.0 / 6.0 + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 * (1.0 / 362880.0 + r2 * (
        -1.0 / 39916800.0 + r2 * (1.0 / 6227020800.0 + r2 * (-1.0 / 1307674368000.0)))))))
    c = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24.0 + r2 * (-1.0 / 720.0 + r2 * (1.0 / 40320.0 + r2 * (
        -1.0 / 3628800.0 + r2 * (1.0 / 479001600.0 + r2 * (-1.0 / 87178291200.0 + r2 / 20922789888000.0)))))))
    q = np.int64(k) & 3
    swap = (q & 1) == 1
    sin_sign = 1.0 - 2.0 * ((q >> 1) & 1)
    cos_sign = 1.0 - 2.0 * (((q + 1) >> 1) & 1)
    return sin_sign * (c if swap else s), cos_sign * (s if swap else c)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _atan2(y, x):
    """``atan2(y, x)`` in (-pi, pi]: octant reduction, then tan(pi/12) steps and an odd series (error < 1e-15)."""
    ax = abs(x)
    ay = abs(y)
    big = max(ax, ay)
    t = min(ax, ay) / big if big > 0.0 else 0.0
    far = t > _TAN_PI_12
    u = (t * _SQRT3 - 1.0) / (_SQRT3 + t) if far else t
    u2 = u * u
    a = u + u * u2 * (-1.0 / 3.0 + u2 * (1.0 / 5.0 + u2 * (-1.0 / 7.0 + u2 * (1.0 / 9.0 + u2 * (-1.0 / 11.0 + u2 * (
        1.0 / 13.0 + u2 * (-1.0 / 15.0 + u2 * (1.0 / 17.0 + u2 * (-1.0 / 19.0 + u2 * (1.0 / 21.0 + u2 * (
            -1.0 / 23.0)))))))))))
    if far:
        a += math.pi / 6.0
    if ay > ax:
        a = 0.5 * math.pi - a
    if x < 0.0:
        a = math.pi - a
    return -a if y < 0.0 else a


@numba.njit(cache=True, inline="always")
def _wrap(i, n):
    """``i % n``, without an integer division when ``-n <= i < 2 n`` (cell indices lie just around ``[0, n)``).

    Any other ``i`` (a huge or non-finite coordinate converted to an integer) takes the
    division, so that an index is always inside the table.
    """
    if i >= n:
        i -= n
        return i if i < n else i % n
    if i < 0:
        i += n
        return i if i >= 0 else i % n
    return i


@numba.njit(cache=True, fastmath={"contract"}, error_model="numpy", **NOALIAS)
def _block_geometry(tables, t_c, lon, lat, psi, start, n, lon_r, lat_r, c2, s2):
    """Reference-frame sky position and ``cos/sin(2 psi_eff)`` of draws ``start .. start + n``.

    The constellation at ``t_c`` is ``R(t_c)`` (linear in a table over one period) times the
    reference one; the direction and the polarization basis are rotated into the reference
    frame, where the sky table lives, and the polarization angle gains the angle between the
    rotated and the canonical basis (``psi_eff = psi + delta``).
    """
    prefer_wide_vectors()
    rotations = tables.rotations
    period = tables.period
    step = tables.rot_times[1] - tables.rot_times[0]
    n_rot = tables.rot_times.size
    for b in range(n):
        d = start + b
        tm = t_c[d] - period * math.floor(t_c[d] / period)
        x = tm / step
        i = math.floor(x)
        f = x - i
        i0 = _wrap(np.int64(i), n_rot)
        i1 = _wrap(i0 + 1, n_rot)
        r = rotations[i0]
        q = rotations[i1]
        sl, cl = _sincos(lon[d])
        sb, cb = _sincos(lat[d])
        k0, k1, k2 = -cb * cl, -cb * sl, -sb
        # R^T k and R^T u with R = (1 - f) R_i0 + f R_i1; u = (sin lon, -cos lon, 0)
        kr0 = (1.0 - f) * (r[0, 0] * k0 + r[1, 0] * k1 + r[2, 0] * k2) + f * (q[0, 0] * k0 + q[1, 0] * k1 + q[2, 0] * k2)
        kr1 = (1.0 - f) * (r[0, 1] * k0 + r[1, 1] * k1 + r[2, 1] * k2) + f * (q[0, 1] * k0 + q[1, 1] * k1 + q[2, 1] * k2)
        kr2 = (1.0 - f) * (r[0, 2] * k0 + r[1, 2] * k1 + r[2, 2] * k2) + f * (q[0, 2] * k0 + q[1, 2] * k1 + q[2, 2] * k2)
        ur0 = (1.0 - f) * (r[0, 0] * sl - r[1, 0] * cl) + f * (q[0, 0] * sl - q[1, 0] * cl)
        ur1 = (1.0 - f) * (r[0, 1] * sl - r[1, 1] * cl) + f * (q[0, 1] * sl - q[1, 1] * cl)
        ur2 = (1.0 - f) * (r[0, 2] * sl - r[1, 2] * cl) + f * (q[0, 2] * sl - q[1, 2] * cl)
        cbr = math.sqrt(kr0 * kr0 + kr1 * kr1)
        sbr = -kr2
        pole = cbr <= 1e-12
        clr = 1.0 if pole else -kr0 / cbr
        slr = 0.0 if pole else -kr1 / cbr
        lat_r[b] = _atan2(sbr, cbr)
        lon_ref = _atan2(slr, clr)
        lon_r[b] = lon_ref + 2.0 * math.pi if lon_ref < 0.0 else lon_ref
        along_u = ur0 * slr - ur1 * clr
        along_v = -ur0 * sbr * clr - ur1 * sbr * slr + ur2 * cbr
        norm2 = along_u * along_u + along_v * along_v
        c2d = (along_u * along_u - along_v * along_v) / norm2
        s2d = 2.0 * along_u * along_v / norm2
        s2p, c2p = _sincos(2.0 * psi[d])
        c2[b] = c2p * c2d - s2p * s2d
        s2[b] = s2p * c2d + c2p * s2d


@numba.njit(cache=True, inline="always", error_model="numpy")
def sky_cell(dlon, lat0, dlat, n_lon, n_lat, lon, lat):
    """Bilinear cell of the sky table at (lon, lat) [rad]: ``i0, i1, j`` and the weights ``w00, w10, w01, w11``
    of nodes (i0, j), (i1, j), (i0, j + 1), (i1, j + 1) (longitude periodic, latitude clamped to the
    poles' cell)."""
    x = lon / dlon
    i = np.int64(math.floor(x))
    fx = x - i
    y = (lat - lat0) / dlat
    j = min(max(np.int64(math.floor(y)), 0), n_lat - 2)
    fy = y - j
    i0 = _wrap(i, n_lon)
    return (i0, _wrap(i0 + 1, n_lon), j, (1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy)


@numba.njit(cache=True, fastmath={"contract"}, error_model="numpy", **NOALIAS)
def _block_sky(tables, lon_r, lat_r, n, rows, u):
    """Bilinear lookup of the flattened sky coefficients at each draw's (lon_r, lat_r): ``u[k, b]`` (float32).

    ``tables.sky_rows[lon, lat]`` holds a node's real parts, then its imaginary parts, so each
    draw's four corners are four contiguous rows: the weighted sum runs along them into
    ``rows[b, :]``, vectorised, with the weights rounded to float32; one transpose (in 8 x 8
    tiles of vector shuffles, :func:`~memforecast.grid.jit.transpose_tile`) then gives the
    layout that the coefficient step reads along draws: row ``k`` of ``u`` holds coefficient
    ``k``'s real parts, row ``n_k + k`` its imaginary parts (``n_k`` = half a table row).
    """
    prefer_wide_vectors()
    table = tables.sky_rows
    n_lon = table.shape[0]
    n_lat = table.shape[1]
    width = table.shape[2]
    for b in range(n):
        i0, i1, j, w00, w10, w01, w11 = sky_cell(tables.dlon, tables.lat0, tables.dlat, n_lon, n_lat, lon_r[b],
                                                 lat_r[b])
        v00, v10, v01, v11 = np.float32(w00), np.float32(w10), np.float32(w01), np.float32(w11)
        a, c, d, e = table[i0, j], table[i1, j], table[i0, j + 1], table[i1, j + 1]
        out = rows[b]
        for k in range(width):
            out[k] = v00 * a[k] + v10 * c[k] + v01 * d[k] + v11 * e[k]
    for first_draw in range(0, DRAW_BLOCK, TILE):  # every column (a partial block's extra ones are not read)
        for first_k in range(0, width, TILE):
            transpose_tile(rows, first_draw, first_k, u)


@numba.njit(cache=True, fastmath={"contract"}, error_model="numpy", **NOALIAS)
def _block_mode_factors(tables, inclination, phase, c2, s2, start, n, cell, frac, pw_re, pw_im, al_re, al_im,
                        be_re, be_im):
    """Each mode's factors of the two sky patterns, per draw: ``gamma_{jn} = alpha_j U+_n + beta_j Ux_n``.

    ``gamma_{jn} = e^{-i m_j phi'} (U~+_n P_j + i U~x_n X_j)`` with the sky coefficients rotated
    by ``psi_eff`` (``U~+ = c U+ + s Ux``, ``U~x = -s U+ + c Ux``; ``c, s = cos, sin 2 psi_eff``)
    regroups as ``alpha_j = e^{-i m_j phi'} (c P_j - i s X_j)``, ``beta_j = e^{-i m_j phi'}
    (s P_j + i c X_j)`` (docs/grid.md, Eqs. G3 and G3').  ``P_j(iota)``, ``X_j(iota)`` are linear
    in a fine table (each draw's cell found once); ``e^{-i m phi'}`` (``phi' = pi/2 - phase``)
    comes by recurrence in ``pw[m, b]``.  Computed in float64, stored as float32.
    """
    prefer_wide_vectors()
    n_iota = tables.iota_axis.size
    diota = tables.iota_axis[1] - tables.iota_axis[0]
    for b in range(n):
        x = inclination[start + b] / diota
        i = min(max(np.int64(math.floor(x)), 0), n_iota - 2)
        cell[b] = i
        frac[b] = x - i
    # e^{-i m phi'} by recurrence in m, each step vectorised over the draws (pw[1] holds e^{-i phi'})
    for b in range(n):
        s1p, c1p = _sincos(0.5 * math.pi - phase[start + b])
        pw_re[0, b] = 1.0
        pw_im[0, b] = 0.0
        pw_re[1, b] = c1p
        pw_im[1, b] = -s1p
    for m in range(2, pw_re.shape[0]):
        for b in range(n):
            pw_re[m, b] = pw_re[m - 1, b] * pw_re[1, b] - pw_im[m - 1, b] * pw_im[1, b]
            pw_im[m, b] = pw_re[m - 1, b] * pw_im[1, b] + pw_im[m - 1, b] * pw_re[1, b]
    for j in range(tables.mode_m.size):
        p_row = tables.harm_p[j]
        x_row = tables.harm_x[j]
        m = np.int64(tables.mode_m[j])
        for b in range(DRAW_BLOCK):  # every column (fixed width; a partial block's extra ones are not read)
            i = cell[b]
            fr = frac[b]
            hp = (1.0 - fr) * p_row[i] + fr * p_row[i + 1]
            hx = (1.0 - fr) * x_row[i] + fr * x_row[i + 1]
            c_p, s_x, s_p, c_x = c2[b] * hp, s2[b] * hx, s2[b] * hp, c2[b] * hx
            pr, pi = pw_re[m, b], pw_im[m, b]
            al_re[j, b] = pr * c_p + pi * s_x
            al_im[j, b] = pi * c_p - pr * s_x
            be_re[j, b] = pr * s_p - pi * c_x
            be_im[j, b] = pi * s_p + pr * c_x


@numba.njit(cache=True, fastmath={"contract"}, error_model="numpy", **NOALIAS)
def _block_coefficients(group, al_re, al_im, be_re, be_im, u, g_re, g_im):
    """``gamma = alpha_j U+ + beta_j Ux`` (docs/grid.md, Eq. G3'; float32) of each draw, for each channel and slot.

    Slot ``s`` is mode ``j = slot_mode[s]`` times sky basis function ``slot_rank[s]``; ``U+``,
    ``Ux`` of channel ``c`` are coefficients ``kp``, ``kp + rank`` of ``u`` (real parts in row ``k``,
    imaginary parts in row ``n_k + k``, see :func:`_block_sky`).  Channel ``c`` of draw ``b``
    goes to column ``c * DRAW_BLOCK + b`` of ``g_re``, ``g_im`` (slots along the rows).
    Compiled with 256-bit vectors (no :func:`~memforecast.grid.jit.prefer_wide_vectors`): its
    eight streams of loads per store ran 2-4 ns per draw slower at 512 bits.
    """
    rank = group.rank
    n_k = u.shape[0] // 2
    for c in range(group.n_channels):
        base = group.sky_offset + 2 * c * rank
        for s in range(group.slot_mode.size):
            j = group.slot_mode[s]
            kp = base + group.slot_rank[s]
            kx = kp + rank
            out_re = g_re[s, c * DRAW_BLOCK:(c + 1) * DRAW_BLOCK]
            out_im = g_im[s, c * DRAW_BLOCK:(c + 1) * DRAW_BLOCK]
            up_re, up_im, ux_re, ux_im = u[kp], u[n_k + kp], u[kx], u[n_k + kx]
            ar, ai, br, bi = al_re[j], al_im[j], be_re[j], be_im[j]
            for b in range(DRAW_BLOCK):  # every column (a fixed width vectorises better); see AE_COLUMNS
                out_re[b] = ar[b] * up_re[b] - ai[b] * up_im[b] + br[b] * ux_re[b] - bi[b] * ux_im[b]
                out_im[b] = ar[b] * up_im[b] + ai[b] * up_re[b] + br[b] * ux_im[b] + bi[b] * ux_re[b]


@numba.njit(cache=True, fastmath={"contract"}, error_model="numpy", **NOALIAS)
def hermitian_forms(packed, dim, memory_start, g_re, g_im, n_columns, acc_re, acc_im, total, memory):
    """``gamma^H Q gamma`` for every column of ``g`` at once, from Q's packed upper triangle.

    With ``Q = Qr + i Qi`` Hermitian, ``gamma^H Q gamma = sum_i Qr_ii |g_i|^2 +
    2 sum_i Re(conj(g_i) sum_{j > i} Q_ij g_j)``: each stored entry is read once and
    multiplies a whole row of ``g`` (the first ``n_columns``: draws of one event times
    channels, contiguous): the inner loop vectorises over draws and needs no
    horizontal reductions.  Rows run from
    the last slot down, so after row ``memory_start`` the partial sum is the
    memory-only form (memory slots are the last ones).  float32 throughout
    (rounding Q to float32 costs < 1e-7 of SNR^2); the order of every sum is
    fixed.  ``acc_re``, ``acc_im`` are scratch of at least as many columns.  ``n_columns`` must be
    a compile-time constant (a literal): each width gets its own machine code, with the loops
    over columns laid out for it (1.4x faster than a run-time width).
    """
    n_columns = numba.literally(n_columns)
    prefer_wide_vectors()
    n_upper = dim * (dim + 1) // 2
    two = np.float32(2.0)
    zero = np.float32(0.0)
    for col in range(n_columns):
        total[col] = zero
        memory[col] = zero
    for i in range(dim - 1, -1, -1):
        row = packed_row_start(i, dim)
        for col in range(n_columns):
            acc_re[col] = zero
            acc_im[col] = zero
        for j in range(i + 1, dim):
            k = row + j - i
            qr = packed[k]
            qi = packed[n_upper + k]
            xr_row = g_re[j]
            xi_row = g_im[j]
            for col in range(n_columns):
                acc_re[col] = acc_re[col] + qr * xr_row[col] - qi * xi_row[col]
                acc_im[col] = acc_im[col] + qr * xi_row[col] + qi * xr_row[col]
        qd = packed[row]
        for col in range(n_columns):
            xr = g_re[i, col]
            xi = g_im[i, col]
            total[col] += qd * (xr * xr + xi * xi) + two * (xr * acc_re[col] + xi * acc_im[col])
        if i == memory_start:
            for col in range(n_columns):
                memory[col] = total[col]


@numba.njit(cache=True)
def draw_order(event, n_events):
    """The draws grouped by event: a stable counting sort of ``event`` (values in ``[0, n_events)``).

    Returns the permutation ``order`` with ``event[order]`` non-decreasing and, within one
    event, the draws in their given order: what ``np.argsort(event, kind="stable")`` gives,
    in O(n + n_events) instead of a comparison sort.
    """
    start = np.zeros(n_events + 1, dtype=np.int64)
    for d in range(event.size):
        start[event[d] + 1] += 1
    for e in range(n_events):
        start[e + 1] += start[e]
    order = np.empty(event.size, dtype=np.int64)
    for d in range(event.size):
        e = event[d]
        order[start[e]] = d
        start[e] += 1
    return order


@numba.njit(cache=True)
def draw_blocks(event, block, order):
    """Start of each run of at most ``block`` consecutive draws of one event.

    The draws are taken in the order ``order`` (:func:`draw_order`), or as they are if
    ``order`` is None (then they must be grouped by event); a run's positions index that
    sequence.
    """
    n = event.size
    starts = np.empty(n + 1, dtype=np.int64)
    count = 0
    run = 0
    previous = -1
    for p in range(n):
        e = event[p] if order is None else event[order[p]]
        if p == 0 or e != previous or run == block:
            starts[count] = p
            count += 1
            run = 0
        run += 1
        previous = e
    starts[count] = n
    return starts[:count + 1].copy()


@numba.njit(cache=True, **NOALIAS)
def _contract_group(group, packed, g_re, g_im, n_draws, acc_re, acc_im, total, memory, out_tot, out_mem):
    """Add a group's SNR^2 (summed over its channels) of ``n_draws`` draws to ``out_tot``, ``out_mem``.

    The forms run over all :data:`AE_COLUMNS` (two channels) or :data:`T_COLUMNS` (one) columns."""
    prefer_wide_vectors()
    if group.n_channels == 2:
        hermitian_forms(packed, group.slot_mode.size, group.memory_start, g_re, g_im, AE_COLUMNS, acc_re, acc_im,
                        total, memory)
    else:
        hermitian_forms(packed, group.slot_mode.size, group.memory_start, g_re, g_im, T_COLUMNS, acc_re, acc_im,
                        total, memory)
    for c in range(group.n_channels):
        for b in range(n_draws):
            out_tot[b] += total[c * DRAW_BLOCK + b]
            out_mem[b] += memory[c * DRAW_BLOCK + b]


@numba.njit(cache=True, inline="always")
def _outside(bounds, d, distance, inclination, phase, psi, lon, lat, t_c):
    """1 if an input of draw ``d`` lies outside its closed interval ``bounds[p]`` (or is NaN), else 0.

    Written without short-circuits (``&`` of comparisons), so that the loop around it vectorises."""
    inside = ((bounds[0, 0] <= distance[d]) & (distance[d] <= bounds[0, 1])
              & (bounds[1, 0] <= inclination[d]) & (inclination[d] <= bounds[1, 1])
              & (bounds[2, 0] <= phase[d]) & (phase[d] <= bounds[2, 1])
              & (bounds[3, 0] <= psi[d]) & (psi[d] <= bounds[3, 1])
              & (bounds[4, 0] <= lon[d]) & (lon[d] <= bounds[4, 1])
              & (bounds[5, 0] <= lat[d]) & (lat[d] <= bounds[5, 1])
              & (bounds[6, 0] <= t_c[d]) & (t_c[d] <= bounds[6, 1]))
    return np.int64(1) - np.int64(inside)


@numba.njit(cache=True, nogil=True, error_model="numpy", **NOALIAS)
def evaluate_draws(tables, prep_ae, prep_t, blocks, order, event, distance, inclination, phase, psi, lon, lat, t_c,
                   bounds, out_tot, out_mem, first, last):
    """SNR_tot and SNR_mem of each draw of prepared events (angles in rad, distance in Mpc).

    The draws are taken grouped by event: in the order ``order`` (:func:`draw_order`; each
    block's angles are then gathered into scratch and its results written back to their
    draws' places), or as they come if ``order`` is None (numba compiles that case without
    the indirection).  ``blocks`` (:func:`draw_blocks`) cuts that sequence into
    runs of at most :data:`DRAW_BLOCK` draws of one event.  ``bounds[p] = (low, high)`` is the
    allowed closed interval of input ``p`` (distance, inclination, phase, psi, lon, lat, t_c;
    :func:`memforecast.physics.params.closed_bounds`): the kernel returns how many of its draws have an
    input outside (or NaN), checked as it reads them, so that the caller can reject them without
    a pass of its own (those draws' results are meaningless, but every table index stays inside
    its table).  Per run, the draws' geometry,
    sky coefficients and mode factors are computed side by side (vectorised over the
    draws), then their coefficient vectors ``gamma`` (one per channel and draw) are the
    columns of one matrix that the event's packed Gram matrices contract in one pass
    (:func:`hermitian_forms`).  Runs over the blocks ``first <= k < last`` without
    the GIL (threads take disjoint ranges); a draw's result does not depend on
    which thread computed it.
    """
    prefer_wide_vectors()
    n_modes = tables.mode_m.size
    n_sky = tables.sky_re.shape[2]
    max_m = 0
    for j in range(n_modes):
        max_m = max(max_m, np.int64(tables.mode_m[j]))
    width = 2 * DRAW_BLOCK
    lon_r = np.empty(DRAW_BLOCK)
    lat_r = np.empty(DRAW_BLOCK)
    # zeroed, because the fixed-width loops also read a partial block's unused columns
    c2 = np.zeros(DRAW_BLOCK)
    s2 = np.zeros(DRAW_BLOCK)
    sky_rows = np.zeros((DRAW_BLOCK, 2 * n_sky), dtype=np.float32)
    u = np.zeros((2 * n_sky, DRAW_BLOCK), dtype=np.float32)
    cell = np.zeros(DRAW_BLOCK, dtype=np.int64)
    frac = np.zeros(DRAW_BLOCK)
    pw_re = np.zeros((max(max_m, 1) + 1, DRAW_BLOCK))  # rows m = 0 .. max_m (at least 0 and 1)
    pw_im = np.zeros((max(max_m, 1) + 1, DRAW_BLOCK))
    al_re = np.zeros((n_modes, DRAW_BLOCK), dtype=np.float32)
    al_im = np.zeros((n_modes, DRAW_BLOCK), dtype=np.float32)
    be_re = np.zeros((n_modes, DRAW_BLOCK), dtype=np.float32)
    be_im = np.zeros((n_modes, DRAW_BLOCK), dtype=np.float32)
    g_ae_re = np.zeros((tables.ae.slot_mode.size, width), dtype=np.float32)
    g_ae_im = np.zeros_like(g_ae_re)
    g_t_re = np.zeros((tables.t.slot_mode.size, width), dtype=np.float32)
    g_t_im = np.zeros_like(g_t_re)
    acc_re = np.empty(width, dtype=np.float32)
    acc_im = np.empty(width, dtype=np.float32)
    total = np.empty(width, dtype=np.float32)
    memory = np.empty(width, dtype=np.float32)
    sum_tot = np.empty(DRAW_BLOCK)
    sum_mem = np.empty(DRAW_BLOCK)
    gathered = np.zeros((6, DRAW_BLOCK))  # a block's t_c, lon, lat, psi, inclination, phase (with ``order``)
    invalid = 0
    for k in range(first, last):
        start, stop = blocks[k], blocks[k + 1]
        n = stop - start
        e = event[start] if order is None else event[order[start]]
        if math.isnan(prep_ae[e, 0]):
            for p in range(start, stop):
                d = p if order is None else order[p]
                invalid += _outside(bounds, d, distance, inclination, phase, psi, lon, lat, t_c)
                out_tot[d] = np.nan
                out_mem[d] = np.nan
            continue
        if order is None:
            b_t_c, b_lon, b_lat, b_psi, b_iota, b_phase, b_start = t_c, lon, lat, psi, inclination, phase, start
        else:
            for b in range(n):
                d = order[start + b]
                gathered[0, b] = t_c[d]
                gathered[1, b] = lon[d]
                gathered[2, b] = lat[d]
                gathered[3, b] = psi[d]
                gathered[4, b] = inclination[d]
                gathered[5, b] = phase[d]
            b_t_c, b_lon, b_lat, b_psi, b_iota, b_phase, b_start = (gathered[0], gathered[1], gathered[2], gathered[3],
                                                                     gathered[4], gathered[5], 0)
        _block_geometry(tables, b_t_c, b_lon, b_lat, b_psi, b_start, n, lon_r, lat_r, c2, s2)
        _block_sky(tables, lon_r, lat_r, n, sky_rows, u)
        _block_mode_factors(tables, b_iota, b_phase, c2, s2, b_start, n, cell, frac, pw_re, pw_im, al_re, al_im,
                            be_re, be_im)
        _block_coefficients(tables.ae, al_re, al_im, be_re, be_im, u, g_ae_re, g_ae_im)
        _block_coefficients(tables.t, al_re, al_im, be_re, be_im, u, g_t_re, g_t_im)
        sum_tot[:] = 0.0
        sum_mem[:] = 0.0
        _contract_group(tables.ae, prep_ae[e], g_ae_re, g_ae_im, n, acc_re, acc_im, total, memory, sum_tot, sum_mem)
        _contract_group(tables.t, prep_t[e], g_t_re, g_t_im, n, acc_re, acc_im, total, memory, sum_tot, sum_mem)
        for b in range(n):
            d = start + b if order is None else order[start + b]
            invalid += _outside(bounds, d, distance, inclination, phase, psi, lon, lat, t_c)
            inv_d2 = 1.0 / (distance[d] * distance[d])
            out_tot[d] = math.sqrt(max(sum_tot[b], 0.0) * inv_d2)
            out_mem[d] = math.sqrt(max(sum_mem[b], 0.0) * inv_d2)
    return invalid


# -- one shot: one draw per event, the draws of DRAW_BLOCK events side by side -----------------------


@numba.njit(cache=True, **NOALIAS)
def _transpose_rows(src, n_rows, dst):
    """``dst[k, r] = src[r, k]`` for the first ``n_rows`` rows of ``src`` (``dst`` has :data:`DRAW_BLOCK` columns).

    Whole 8 x 8 tiles move with vector shuffles (:func:`~memforecast.grid.jit.transpose_tile`),
    the rest one by one; only values move.
    """
    width = src.shape[1]
    tiled_rows = n_rows - n_rows % TILE
    tiled_cols = width - width % TILE
    for r in range(0, tiled_rows, TILE):
        for k in range(0, tiled_cols, TILE):
            transpose_tile(src, r, k, dst)
    for r in range(tiled_rows):
        for k in range(tiled_cols, width):
            dst[k, r] = src[r, k]
    for r in range(tiled_rows, n_rows):
        for k in range(width):
            dst[k, r] = src[r, k]


@numba.njit(cache=True, error_model="numpy", **NOALIAS)
def hermitian_forms_per_draw(packed_t, dim, memory_start, g_re, g_im, n_channels, acc_re, acc_im, total, memory):
    """:func:`hermitian_forms` where each draw has its own Q: column ``c * DRAW_BLOCK + b`` (channel ``c``
    of draw ``b``) takes Q's packed upper triangle from column ``b`` of ``packed_t`` (entries along the rows).

    Every column gets the arithmetic of :func:`hermitian_forms`, in the same order and with the
    same fused multiply-adds (the ones LLVM forms there under ``fastmath={"contract"}``, written
    out with :func:`~memforecast.grid.jit.fma`, so that no compilation can pick others): the same
    bits. The loops run over the :data:`DRAW_BLOCK` draws, vectorised, with Q's entries loaded
    per draw instead of broadcast. ``n_channels`` must be a literal.
    """
    n_channels = numba.literally(n_channels)
    prefer_wide_vectors()
    n_upper = dim * (dim + 1) // 2
    two = np.float32(2.0)
    zero = np.float32(0.0)
    for col in range(n_channels * DRAW_BLOCK):
        total[col] = zero
        memory[col] = zero
    for i in range(dim - 1, -1, -1):
        row = packed_row_start(i, dim)
        for col in range(n_channels * DRAW_BLOCK):
            acc_re[col] = zero
            acc_im[col] = zero
        for j in range(i + 1, dim):
            k = row + j - i
            qr = packed_t[k]
            qi = packed_t[n_upper + k]
            xr_row = g_re[j]
            xi_row = g_im[j]
            for c in range(n_channels):
                for b in range(DRAW_BLOCK):
                    col = c * DRAW_BLOCK + b
                    # acc + qr xr - qi xi and acc + qr xi + qi xr, each product fused in turn
                    acc_re[col] = fma(-qi[b], xi_row[col], fma(qr[b], xr_row[col], acc_re[col]))
                    acc_im[col] = fma(qi[b], xr_row[col], fma(qr[b], xi_row[col], acc_im[col]))
        qd = packed_t[row]
        for c in range(n_channels):
            for b in range(DRAW_BLOCK):
                col = c * DRAW_BLOCK + b
                xr = g_re[i, col]
                xi = g_im[i, col]
                # qd (xr^2 + xi^2) + 2 (xr acc_re + xi acc_im)
                norm2 = fma(xr, xr, xi * xi)
                cross = fma(xr, acc_re[col], xi * acc_im[col])
                total[col] = total[col] + fma(qd[b], norm2, two * cross)
        if i == memory_start:
            for col in range(n_channels * DRAW_BLOCK):
                memory[col] = total[col]


@numba.njit(cache=True, **NOALIAS)
def _contract_group_per_draw(group, packed_t, g_re, g_im, n_draws, acc_re, acc_im, total, memory, out_tot,
                             out_mem):
    """:func:`_contract_group` with one Q per draw (:func:`hermitian_forms_per_draw`)."""
    prefer_wide_vectors()
    if group.n_channels == 2:
        hermitian_forms_per_draw(packed_t, group.slot_mode.size, group.memory_start, g_re, g_im, 2, acc_re, acc_im,
                                 total, memory)
    else:
        hermitian_forms_per_draw(packed_t, group.slot_mode.size, group.memory_start, g_re, g_im, 1, acc_re, acc_im,
                                 total, memory)
    for c in range(group.n_channels):
        for b in range(n_draws):
            out_tot[b] += total[c * DRAW_BLOCK + b]
            out_mem[b] += memory[c * DRAW_BLOCK + b]


@numba.njit(cache=True, nogil=True, error_model="numpy", **NOALIAS)
def snr_events(intrinsic, tables, log_mass, log_q, chi1, chi2, distance, inclination, phase, psi, lon, lat, t_c,
               bounds, status, out_tot, out_mem, first, last):
    """SNR_tot and SNR_mem of events ``first <= e < last``, one draw each (the one-shot path).

    Stage 1 (:func:`prepare_events`) and stage 2 (:func:`evaluate_draws`) in one pass, :data:`DRAW_BLOCK`
    events at a time: their Gram matrices are interpolated into scratch (in cache), turned so
    that entry ``k`` of every event is one row, and the events' draws run side by side through
    the stage-2 steps as one block (each draw's numbers are those of the two stages run one
    after the other, bit for bit: every step works column by column). ``status`` gets
    :func:`prepare_events`'s codes (NaN results outside the grid); ``bounds`` and the return
    value are :func:`evaluate_draws`'s. Runs without the GIL.
    """
    prefer_wide_vectors()
    n_modes = tables.mode_m.size
    n_sky = tables.sky_re.shape[2]
    max_m = 0
    for j in range(n_modes):
        max_m = max(max_m, np.int64(tables.mode_m[j]))
    width = 2 * DRAW_BLOCK
    p_ae = intrinsic.table_ae.shape[4]
    p_t = intrinsic.table_t.shape[4]
    q_ae = np.zeros((DRAW_BLOCK, p_ae), dtype=np.float32)
    q_t = np.zeros((DRAW_BLOCK, p_t), dtype=np.float32)
    q_ae_t = np.zeros((p_ae, DRAW_BLOCK), dtype=np.float32)
    q_t_t = np.zeros((p_t, DRAW_BLOCK), dtype=np.float32)
    lon_r = np.empty(DRAW_BLOCK)
    lat_r = np.empty(DRAW_BLOCK)
    c2 = np.zeros(DRAW_BLOCK)
    s2 = np.zeros(DRAW_BLOCK)
    sky_rows = np.zeros((DRAW_BLOCK, 2 * n_sky), dtype=np.float32)
    u = np.zeros((2 * n_sky, DRAW_BLOCK), dtype=np.float32)
    cell = np.zeros(DRAW_BLOCK, dtype=np.int64)
    frac = np.zeros(DRAW_BLOCK)
    pw_re = np.zeros((max(max_m, 1) + 1, DRAW_BLOCK))
    pw_im = np.zeros((max(max_m, 1) + 1, DRAW_BLOCK))
    al_re = np.zeros((n_modes, DRAW_BLOCK), dtype=np.float32)
    al_im = np.zeros((n_modes, DRAW_BLOCK), dtype=np.float32)
    be_re = np.zeros((n_modes, DRAW_BLOCK), dtype=np.float32)
    be_im = np.zeros((n_modes, DRAW_BLOCK), dtype=np.float32)
    g_ae_re = np.zeros((tables.ae.slot_mode.size, width), dtype=np.float32)
    g_ae_im = np.zeros_like(g_ae_re)
    g_t_re = np.zeros((tables.t.slot_mode.size, width), dtype=np.float32)
    g_t_im = np.zeros_like(g_t_re)
    acc_re = np.empty(width, dtype=np.float32)
    acc_im = np.empty(width, dtype=np.float32)
    total = np.empty(width, dtype=np.float32)
    memory = np.empty(width, dtype=np.float32)
    sum_tot = np.empty(DRAW_BLOCK)
    sum_mem = np.empty(DRAW_BLOCK)
    invalid = 0
    for start in range(first, last, DRAW_BLOCK):
        stop = min(start + DRAW_BLOCK, last)
        n = stop - start
        _prepare_range(intrinsic, log_mass, log_q, chi1, chi2, q_ae, q_t, status, start, stop, start)
        _transpose_rows(q_ae, n, q_ae_t)
        _transpose_rows(q_t, n, q_t_t)
        _block_geometry(tables, t_c, lon, lat, psi, start, n, lon_r, lat_r, c2, s2)
        _block_sky(tables, lon_r, lat_r, n, sky_rows, u)
        _block_mode_factors(tables, inclination, phase, c2, s2, start, n, cell, frac, pw_re, pw_im, al_re, al_im,
                            be_re, be_im)
        _block_coefficients(tables.ae, al_re, al_im, be_re, be_im, u, g_ae_re, g_ae_im)
        _block_coefficients(tables.t, al_re, al_im, be_re, be_im, u, g_t_re, g_t_im)
        sum_tot[:] = 0.0
        sum_mem[:] = 0.0
        _contract_group_per_draw(tables.ae, q_ae_t, g_ae_re, g_ae_im, n, acc_re, acc_im, total, memory, sum_tot,
                                 sum_mem)
        _contract_group_per_draw(tables.t, q_t_t, g_t_re, g_t_im, n, acc_re, acc_im, total, memory, sum_tot, sum_mem)
        for b in range(n):
            d = start + b
            invalid += _outside(bounds, d, distance, inclination, phase, psi, lon, lat, t_c)
            if status[d] != 0:
                out_tot[d] = np.nan
                out_mem[d] = np.nan
                continue
            inv_d2 = 1.0 / (distance[d] * distance[d])
            out_tot[d] = math.sqrt(max(sum_tot[b], 0.0) * inv_d2)
            out_mem[d] = math.sqrt(max(sum_mem[b], 0.0) * inv_d2)
    return invalid
