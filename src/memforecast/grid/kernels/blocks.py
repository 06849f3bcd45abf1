"""The per-draw steps of stage 2, shared by the two-stage and the one-shot kernels.

A block is at most :data:`DRAW_BLOCK` draws, computed side by side: each step below fills
structure-of-arrays scratch (one column per draw of the block), with plain arithmetic in its
inner loop so that it vectorises over draws: the sines, cosines and arctangents are
polynomial (no libm calls), accurate to a few 1e-16.  The steps, in order: the draws'
reference-frame geometry (:func:`_block_geometry`), the bilinear sky lookup
(:func:`_block_sky`, :func:`sky_cell`; docs/grid.md §2), each mode's factors of the two sky
patterns (:func:`_block_mode_factors`) and the coefficient vectors ``gamma``
(:func:`_block_coefficients`; docs/grid.md, Eqs. G3 and G3'); :func:`_outside` checks a
draw's inputs against their bounds.  The contraction of ``gamma`` with the Gram matrices is
in :mod:`memforecast.grid.kernels.contraction` and :mod:`memforecast.grid.kernels.oneshot`.
Re-exported by :mod:`memforecast.grid.kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..jit import NOALIAS, TILE, prefer_wide_vectors, transpose_tile

#: Draws of one event contracted together: their coefficient vectors form the columns of
#: one (D, n_channels * DRAW_BLOCK) matrix that every packed Gram entry multiplies.
DRAW_BLOCK = 32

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
            for b in range(DRAW_BLOCK):  # every column (a fixed width vectorises better); see contraction.AE_COLUMNS
                out_re[b] = ar[b] * up_re[b] - ai[b] * up_im[b] + br[b] * ux_re[b] - bi[b] * ux_im[b]
                out_im[b] = ar[b] * up_im[b] + ai[b] * up_re[b] + br[b] * ux_im[b] + bi[b] * ux_re[b]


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
