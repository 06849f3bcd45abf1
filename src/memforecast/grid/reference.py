"""The previous kernels, kept as reference implementations (stage 2, the one-shot path, stage 1).

One draw at a time: the prepared Gram matrix is unpacked to full, zero-padded
columns and ``y = Q gamma`` is formed column by column before ``gamma^H y``
(twice the flops of the packed Hermitian form of
``memforecast.grid.kernels.hermitian_forms()``, single-threaded).  The tests use it
as an oracle for :meth:`memforecast.grid.SNRGrid.evaluate`, and
``scripts/bench_lookup.py`` times it beside the production kernel in the same run.
:func:`snr_blocks` is the one-shot path before ``kernels.snr_events``; :func:`prepare_events`
is stage 1 before the events were taken in cell order (one event, one table row at a time).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .kernels import _cubic_weights, _status, sky_cell
from .layout import packed_index
from ..physics.response import equatorial_to_ecliptic


@numba.njit(cache=True)
def _interp_rotation(times, rotations, period, t, out):
    tm = t - period * math.floor(t / period)
    step = times[1] - times[0]
    x = tm / step
    i = int(math.floor(x))
    f = x - i
    n = times.size
    i0 = i % n
    i1 = (i + 1) % n
    for a in range(3):
        for b in range(3):
            out[a, b] = (1.0 - f) * rotations[i0, a, b] + f * rotations[i1, a, b]


@numba.njit(cache=True, fastmath=True)
def _sky_lookup(table_re, table_im, dlon, lat0, dlat, lon, lat, out_re, out_im):
    """Bilinear lookup of the flattened sky coefficients (channel, pattern, rank) at (lon, lat) [rad]."""
    i0, i1, j, w00, w10, w01, w11 = sky_cell(dlon, lat0, dlat, table_re.shape[0], table_re.shape[1], lon, lat)
    a_re, b_re, c_re, d_re = table_re[i0, j], table_re[i1, j], table_re[i0, j + 1], table_re[i1, j + 1]
    a_im, b_im, c_im, d_im = table_im[i0, j], table_im[i1, j], table_im[i0, j + 1], table_im[i1, j + 1]
    for k in range(table_re.shape[2]):
        out_re[k] = w00 * a_re[k] + w10 * b_re[k] + w01 * c_re[k] + w11 * d_re[k]
        out_im[k] = w00 * a_im[k] + w10 * b_im[k] + w01 * c_im[k] + w11 * d_im[k]


@numba.njit(cache=True)
def draw_frame(rot_times, rotations, period, t_c, lon, lat, psi, rot):
    """Direction and polarization angle of a draw in the reference constellation's frame.

    The constellation at ``t_c`` is ``R(t_c)`` times the reference one; the source
    direction and polarization basis are rotated into the reference frame, and the
    polarization angle gains the angle ``delta`` between the rotated and the
    canonical basis (``psi_eff = psi + delta``).  ``rot`` is (3, 3) scratch.

    Returns
    -------
    lon_r, lat_r : float
        Reference-frame ecliptic longitude in [0, 2 pi) and latitude [rad].
    c2, s2 : float
        ``cos(2 psi_eff)``, ``sin(2 psi_eff)``.
    """
    _interp_rotation(rot_times, rotations, period, t_c, rot)
    cl, sl, cb, sb = math.cos(lon), math.sin(lon), math.cos(lat), math.sin(lat)
    k0, k1, k2 = -cb * cl, -cb * sl, -sb
    u0, u1, u2 = sl, -cl, 0.0
    kr0 = rot[0, 0] * k0 + rot[1, 0] * k1 + rot[2, 0] * k2
    kr1 = rot[0, 1] * k0 + rot[1, 1] * k1 + rot[2, 1] * k2
    kr2 = rot[0, 2] * k0 + rot[1, 2] * k1 + rot[2, 2] * k2
    ur0 = rot[0, 0] * u0 + rot[1, 0] * u1 + rot[2, 0] * u2
    ur1 = rot[0, 1] * u0 + rot[1, 1] * u1 + rot[2, 1] * u2
    ur2 = rot[0, 2] * u0 + rot[1, 2] * u1 + rot[2, 2] * u2
    # reference-frame direction: lon_r, lat_r for the table, their sines and cosines algebraically
    cbr = math.sqrt(kr0 * kr0 + kr1 * kr1)
    sbr = -kr2
    if cbr > 1e-12:
        clr = -kr0 / cbr
        slr = -kr1 / cbr
    else:
        clr = 1.0
        slr = 0.0
    lat_r = math.atan2(sbr, cbr)
    lon_r = math.atan2(slr, clr)
    if lon_r < 0.0:
        lon_r += 2.0 * math.pi
    # cos/sin(2 psi_eff) by angle addition
    along_u = ur0 * slr - ur1 * clr
    along_v = -ur0 * sbr * clr - ur1 * sbr * slr + ur2 * cbr
    norm2 = along_u * along_u + along_v * along_v
    c2d = (along_u * along_u - along_v * along_v) / norm2
    s2d = 2.0 * along_u * along_v / norm2
    c2p = math.cos(2.0 * psi)
    s2p = math.sin(2.0 * psi)
    return lon_r, lat_r, c2p * c2d - s2p * s2d, s2p * c2d + c2p * s2d


@numba.njit(cache=True)
def mode_factors(tables, inclination, phase, hp, hx, ph_re, ph_im):
    """``P_j(iota)``, ``X_j(iota)`` (linear in a fine table) and ``e^{-i m_j phi'}``, ``phi' = pi/2 - phase``."""
    n_iota = tables.iota_axis.size
    diota = tables.iota_axis[1] - tables.iota_axis[0]
    x = inclination / diota
    i = int(math.floor(x))
    if i > n_iota - 2:
        i = n_iota - 2
    fr = x - i
    phi_obs = 0.5 * math.pi - phase
    c1p = math.cos(phi_obs)
    s1p = -math.sin(phi_obs)
    # e^{-i m phi'} for m <= 4 by recurrence
    for j in range(tables.mode_m.size):
        hp[j] = (1.0 - fr) * tables.harm_p[j, i] + fr * tables.harm_p[j, i + 1]
        hx[j] = (1.0 - fr) * tables.harm_x[j, i] + fr * tables.harm_x[j, i + 1]
        mj = int(tables.mode_m[j])
        if mj <= 4:
            re, im = 1.0, 0.0
            for _ in range(mj):
                re, im = re * c1p - im * s1p, re * s1p + im * c1p
            ph_re[j] = re
            ph_im[j] = im
        else:
            ph_re[j] = math.cos(tables.mode_m[j] * phi_obs)
            ph_im[j] = -math.sin(tables.mode_m[j] * phi_obs)


@numba.njit(cache=True)
def unpack_columns(packed, dim, pad, out):
    """Packed upper triangles (n, dim (dim + 1)) -> full column layout (n, dim, 2 pad), zero-padded.

    Column j holds ``Q[i, j]`` for the rows i (real parts in [:pad], imaginary parts
    in [pad:]), with ``Q[i, j] = conj(Q[j, i])`` below the stored triangle.
    """
    n_upper = dim * (dim + 1) // 2
    for e in range(packed.shape[0]):
        src = packed[e]
        for j in range(dim):
            column = out[e, j]
            for i in range(dim):
                if i <= j:
                    k = packed_index(i, j, dim)
                    column[i] = src[k]
                    column[pad + i] = src[n_upper + k]
                else:
                    k = packed_index(j, i, dim)
                    column[i] = src[k]
                    column[pad + i] = -src[n_upper + k]
            for i in range(dim, pad):
                column[i] = 0.0
                column[pad + i] = 0.0


def column_layout(packed, dim):
    """float32 column layout (n, dim, 2 pad) of packed matrices, pad = whole 8-float vectors."""
    pad = -(-dim // 8) * 8
    out = np.empty((packed.shape[0], dim, 2 * pad), dtype=np.float32)
    unpack_columns(packed, dim, pad, out)
    return out


@numba.njit(cache=True, fastmath=True)
def _quadratic2(q, ar, ai, br, bi, dim, pad, mem_start, work):
    """``a^H Q a + b^H Q b`` and its memory-only part, for one event's full Hermitian Q (column layout)."""
    yar = work[0]
    yai = work[1]
    ybr = work[2]
    ybi = work[3]
    for i in range(pad):
        yar[i] = 0.0
        yai[i] = 0.0
        ybr[i] = 0.0
        ybi[i] = 0.0
    for j in range(dim):
        xar, xai, xbr, xbi = ar[j], ai[j], br[j], bi[j]
        column = q[j]
        for i in range(pad):
            cr = column[i]
            ci = column[pad + i]
            yar[i] += cr * xar - ci * xai
            yai[i] += cr * xai + ci * xar
            ybr[i] += cr * xbr - ci * xbi
            ybi[i] += cr * xbi + ci * xbr
    total = np.float32(0.0)
    for i in range(pad):
        total += ar[i] * yar[i] + ai[i] * yai[i] + br[i] * ybr[i] + bi[i] * ybi[i]
    memory = 0.0
    for j in range(mem_start, dim):
        column = q[j]
        for i in range(mem_start, dim):
            cr = column[i]
            ci = column[pad + i]
            memory += ar[i] * (cr * ar[j] - ci * ai[j]) + ai[i] * (cr * ai[j] + ci * ar[j])
            memory += br[i] * (cr * br[j] - ci * bi[j]) + bi[i] * (cr * bi[j] + ci * br[j])
    return float(total), memory


@numba.njit(cache=True)
def _coefficients(group, u_re, u_im, c2, s2, hp, hx, ph_re, ph_im, g_re, g_im):
    """``gamma`` of one draw, channel c in row c of ``g_re``, ``g_im``: Eq. G3 of docs/grid.md as written
    (``kernels._block_coefficients`` uses its regrouping, G3')."""
    rank = group.rank
    for c in range(group.n_channels):
        base = group.sky_offset + 2 * c * rank
        for s in range(group.slot_mode.size):
            j = group.slot_mode[s]
            kp = base + group.slot_rank[s]
            kx = kp + rank
            rp_re = c2 * u_re[kp] + s2 * u_re[kx]
            rp_im = c2 * u_im[kp] + s2 * u_im[kx]
            rx_re = -s2 * u_re[kp] + c2 * u_re[kx]
            rx_im = -s2 * u_im[kp] + c2 * u_im[kx]
            a_re = rp_re * hp[j] - rx_im * hx[j]
            a_im = rp_im * hp[j] + rx_re * hx[j]
            g_re[c, s] = ph_re[j] * a_re - ph_im[j] * a_im
            g_im[c, s] = ph_re[j] * a_im + ph_im[j] * a_re


@numba.njit(cache=True)
def evaluate_draws(tables, prep_ae, prep_t, event, distance, inclination, phase, psi, lon, lat, t_c,
                   out_tot, out_mem):
    """SNR_tot and SNR_mem of each draw, one draw at a time (``prep_*`` in :func:`column_layout`)."""
    n_modes = tables.mode_m.size
    pad_ae = prep_ae.shape[2] // 2
    pad_t = prep_t.shape[2] // 2
    rot = np.empty((3, 3))
    u_re = np.empty(tables.sky_re.shape[2])
    u_im = np.empty(tables.sky_re.shape[2])
    g_ae_re = np.zeros((2, pad_ae), dtype=np.float32)
    g_ae_im = np.zeros((2, pad_ae), dtype=np.float32)
    g_t_re = np.zeros((2, pad_t), dtype=np.float32)
    g_t_im = np.zeros((2, pad_t), dtype=np.float32)
    work = np.zeros((4, max(pad_ae, pad_t)), dtype=np.float32)
    hp = np.empty(n_modes)
    hx = np.empty(n_modes)
    ph_re = np.empty(n_modes)
    ph_im = np.empty(n_modes)
    for d in range(event.size):
        e = event[d]
        if math.isnan(prep_ae[e, 0, 0]):
            out_tot[d] = np.nan
            out_mem[d] = np.nan
            continue
        lon_r, lat_r, c2, s2 = draw_frame(tables.rot_times, tables.rotations, tables.period, t_c[d], lon[d], lat[d],
                                          psi[d], rot)
        _sky_lookup(tables.sky_re, tables.sky_im, tables.dlon, tables.lat0, tables.dlat, lon_r, lat_r, u_re, u_im)
        mode_factors(tables, inclination[d], phase[d], hp, hx, ph_re, ph_im)
        _coefficients(tables.ae, u_re, u_im, c2, s2, hp, hx, ph_re, ph_im, g_ae_re, g_ae_im)
        _coefficients(tables.t, u_re, u_im, c2, s2, hp, hx, ph_re, ph_im, g_t_re, g_t_im)
        tot_ae, mem_ae = _quadratic2(prep_ae[e], g_ae_re[0], g_ae_im[0], g_ae_re[1], g_ae_im[1],
                                     tables.ae.slot_mode.size, pad_ae, tables.ae.memory_start, work)
        tot_t, mem_t = _quadratic2(prep_t[e], g_t_re[0], g_t_im[0], g_t_re[1], g_t_im[1],
                                   tables.t.slot_mode.size, pad_t, tables.t.memory_start, work)
        inv_d2 = 1.0 / (distance[d] * distance[d])
        out_tot[d] = math.sqrt(max(tot_ae + tot_t, 0.0) * inv_d2)
        out_mem[d] = math.sqrt(max(mem_ae + mem_t, 0.0) * inv_d2)


def evaluate(grid, prepared, event, distance_mpc, inclination, phase, psi, ecliptic_longitude, ecliptic_latitude,
             t_c=0.0):
    """:meth:`memforecast.grid.SNRGrid.evaluate` through the previous kernel (single thread, any draw order)."""
    event, *arrays = np.broadcast_arrays(np.asarray(event, dtype=np.int64),
                                         *(np.asarray(a, dtype=float) for a in
                                           (distance_mpc, inclination, phase, psi, ecliptic_longitude,
                                            ecliptic_latitude, t_c)))
    flat = [np.array(a).ravel() for a in [event] + arrays]
    columns = [column_layout(prepared.gram_ae, grid.layouts["AE"].size),
               column_layout(prepared.gram_t, grid.layouts["T"].size)]
    tot, mem = np.empty(flat[0].size), np.empty(flat[0].size)
    evaluate_draws(grid.extrinsic_tables, *columns, *flat, tot, mem)
    return tot.reshape(arrays[0].shape), mem.reshape(arrays[0].shape)


#: Events per block of :func:`snr_blocks` (the one-shot path before ``kernels.snr_events``).
SNR_BLOCK = 1024


def snr_blocks(grid, mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra, dec, t_c=0.0):
    """The previous one-shot :meth:`~memforecast.grid.SNRGrid.snr`: :meth:`~memforecast.grid.SNRGrid.prepare`
    then :meth:`~memforecast.grid.SNRGrid.evaluate` (one draw per event, so one block per draw), in blocks of
    :data:`SNR_BLOCK` events.

    The same numbers as :meth:`~memforecast.grid.SNRGrid.snr`, bit for bit (tested);
    ``scripts/bench_lookup.py`` times the two side by side. Events outside the grid give NaN.
    """
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in
                                   (mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra, dec, t_c)))
    shape = arrays[0].shape
    flat = [a.ravel() for a in arrays]
    lon, lat = equatorial_to_ecliptic(flat[8], flat[9])
    lon, lat = np.atleast_1d(lon), np.atleast_1d(lat)
    n = flat[0].size
    tot = np.empty(n)
    mem = np.empty(n)
    for start in range(0, n, SNR_BLOCK):
        part = slice(start, min(n, start + SNR_BLOCK))
        prepared = grid.prepare(*(a[part] for a in flat[:4]), warn=False)
        tot[part], mem[part] = grid.evaluate(prepared, np.arange(part.stop - part.start), flat[4][part],
                                             flat[5][part], flat[6][part], flat[7][part], lon[part], lat[part],
                                             flat[10][part])
    return tot.reshape(shape), mem.reshape(shape)


# -- stage 1 before the cell order (the "previous" line of the stage-1 benchmarks) --------------
@numba.njit(cache=True, nogil=True)
def prepare_events(tables, log_mass, log_q, chi1, chi2, out_ae, out_t, status, first, last):
    """Stage 1 as it was before events were taken in cell order (``kernels.prepare_events`` of b5360aa).

    One event at a time, in the caller's order, one table row at a time (``dst += w * row``):
    the same arithmetic per event as ``memforecast.grid.kernels.prepare_events``, so the
    same bits (tested); ``scripts/bench_lookup.py`` and ``scripts/roofline.py`` time it as the
    previous stage 1.
    """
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
        if bad:
            out_ae[e, :] = np.nan
            out_t[e, :] = np.nan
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
            out_ae[e, k] = dst_ae[k] * (amplitude[pair_ae[k, 0]] * amplitude[pair_ae[k, 1]])
        for k in range(p_t):
            out_t[e, k] = dst_t[k] * (amplitude[pair_t[k, 0]] * amplitude[pair_t[k, 1]])


def prepare(grid, mass_msun, q, chi1z, chi2z):
    """:meth:`~memforecast.grid.SNRGrid.prepare` with the previous stage-1 kernel (:func:`prepare_events`), one thread.

    Returns ``(gram_ae, gram_t, status)`` in the caller's order.
    """
    coordinates = grid._coordinates(mass_msun, q, chi1z, chi2z)
    n = coordinates[0].size
    status = np.empty(n, dtype=np.int8)
    gram_ae = np.empty((n, grid.gram_ae.shape[-1]), dtype=np.float32)
    gram_t = np.empty((n, grid.gram_t.shape[-1]), dtype=np.float32)
    prepare_events(grid.intrinsic_tables, *coordinates, gram_ae, gram_t, status, 0, n)
    return gram_ae, gram_t, status
