"""numba kernels of the grid lookup: intrinsic interpolation and angle contraction.

Plain floats and arrays only (units are handled by :mod:`memforecast.grid.interp`).
Compiled once and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numba
import numpy as np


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
def prepare_events(log_mass, log_q, chi1, chi2, ax_mass, ax_q, ax_c1, ax_c2, table_ae, table_t, log_norm,
                   pair_ae, pair_t, out_ae, out_t, status):
    """Interpolate the packed Gram tables for each event, then restore each mode's power.

    Normalised matrices are interpolated multilinearly, the per-mode log powers
    ``log_norm`` likewise (i.e. geometrically in the powers); entry ``k`` of a
    packed matrix then gets ``sqrt(N_a N_b)`` for its pair of modes
    ``pair[k] = (a, b)``.  ``status[i]`` is 0 inside the grid, else 1 + the
    first axis (0 mass, 1 q, 2 chi1, 3 chi2) on which the event lies outside;
    its outputs are NaN.  Tables have shape (n_q, n_c1, n_c2, n_mass, P).
    """
    n = log_mass.size
    p_ae = table_ae.shape[4]
    p_t = table_t.shape[4]
    n_modes = log_norm.shape[4]
    norm = np.empty(n_modes)
    for e in range(n):
        im, fm = _locate(ax_mass, log_mass[e])
        iq, fq = _locate(ax_q, log_q[e])
        i1, f1 = _locate(ax_c1, chi1[e])
        i2, f2 = _locate(ax_c2, chi2[e])
        bad = 0
        if im < 0:
            bad = 1
        elif iq < 0:
            bad = 2
        elif i1 < 0:
            bad = 3
        elif i2 < 0:
            bad = 4
        status[e] = bad
        if bad:
            out_ae[e, :] = np.nan
            out_t[e, :] = np.nan
            continue
        out_ae[e, :] = 0.0
        out_t[e, :] = 0.0
        norm[:] = 0.0
        for corner in range(16):
            dq = (corner >> 0) & 1
            d1 = (corner >> 1) & 1
            d2 = (corner >> 2) & 1
            dm = (corner >> 3) & 1
            w = (fq if dq else 1.0 - fq) * (f1 if d1 else 1.0 - f1) * (f2 if d2 else 1.0 - f2) * (fm if dm else 1.0 - fm)
            if w == 0.0:
                continue
            a, b, c, d = iq + dq, i1 + d1, i2 + d2, im + dm
            for j in range(n_modes):
                norm[j] += w * log_norm[a, b, c, d, j]
            for k in range(p_ae):
                out_ae[e, k] += w * table_ae[a, b, c, d, k]
            for k in range(p_t):
                out_t[e, k] += w * table_t[a, b, c, d, k]
        for k in range(p_ae):
            out_ae[e, k] *= math.exp(0.5 * (norm[pair_ae[k, 0]] + norm[pair_ae[k, 1]]))
        for k in range(p_t):
            out_t[e, k] *= math.exp(0.5 * (norm[pair_t[k, 0]] + norm[pair_t[k, 1]]))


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


@numba.njit(cache=True)
def _sky_lookup(table_re, table_im, dlon, lat0, dlat, lon, lat, out_re, out_im):
    """Bilinear lookup of sky coefficients (channels, 2, R) at (lon, lat) [rad]."""
    n_lon = table_re.shape[0]
    n_lat = table_re.shape[1]
    x = lon / dlon
    i = int(math.floor(x))
    fx = x - i
    i0 = i % n_lon
    i1 = (i + 1) % n_lon
    y = (lat - lat0) / dlat
    j = int(math.floor(y))
    if j < 0:
        j = 0
    if j > n_lat - 2:
        j = n_lat - 2
    fy = y - j
    w00 = (1.0 - fx) * (1.0 - fy)
    w10 = fx * (1.0 - fy)
    w01 = (1.0 - fx) * fy
    w11 = fx * fy
    for c in range(table_re.shape[2]):
        for p in range(2):
            for r in range(table_re.shape[4]):
                out_re[c, p, r] = (w00 * table_re[i0, j, c, p, r] + w10 * table_re[i1, j, c, p, r]
                                   + w01 * table_re[i0, j + 1, c, p, r] + w11 * table_re[i1, j + 1, c, p, r])
                out_im[c, p, r] = (w00 * table_im[i0, j, c, p, r] + w10 * table_im[i1, j, c, p, r]
                                   + w01 * table_im[i0, j + 1, c, p, r] + w11 * table_im[i1, j + 1, c, p, r])


@numba.njit(cache=True)
def _quadratic(q, g_re, g_im, dim, mem_start, both):
    """``g^H Q g`` for packed Hermitian Q (upper triangle, real then imaginary),
    for 1 or 2 vectors sharing Q (rows of g); returns (total, memory-only) summed over vectors."""
    n_upper = dim * (dim + 1) // 2
    total = 0.0
    memory = 0.0
    idx = 0
    for i in range(dim):
        for j in range(i, dim):
            qr = q[idx]
            qi = q[n_upper + idx]
            idx += 1
            acc = 0.0
            for v in range(both):
                zr = qr * g_re[v, j] - qi * g_im[v, j]
                zi = qr * g_im[v, j] + qi * g_re[v, j]
                acc += g_re[v, i] * zr + g_im[v, i] * zi
            if j != i:
                acc *= 2.0
            total += acc
            if i >= mem_start:
                memory += acc
    return total, memory


@numba.njit(cache=True)
def evaluate_draws(event, distance, inclination, phase, psi, lon, lat, t_c,
                   prep_ae, prep_t, slot_mode_ae, slot_rank_ae, slot_mode_t, slot_rank_t, mode_m,
                   iota_axis, harm_p, harm_x,
                   sky_ae_re, sky_ae_im, sky_t_re, sky_t_im, dlon, lat0, dlat,
                   rot_times, rotations, period, out_tot, out_mem):
    """SNR_tot and SNR_mem of each draw of a prepared event (angles in rad, distance in Mpc)."""
    n_draws = event.size
    dim_ae = slot_mode_ae.size
    dim_t = slot_mode_t.size
    n_modes = mode_m.size
    mem_ae = dim_ae
    for s in range(dim_ae):
        if slot_mode_ae[s] == n_modes - 1:
            mem_ae = s
            break
    mem_t = dim_t
    for s in range(dim_t):
        if slot_mode_t[s] == n_modes - 1:
            mem_t = s
            break
    rot = np.empty((3, 3))
    u_ae_re = np.empty((2, 2, sky_ae_re.shape[4]))
    u_ae_im = np.empty((2, 2, sky_ae_re.shape[4]))
    u_t_re = np.empty((1, 2, sky_t_re.shape[4]))
    u_t_im = np.empty((1, 2, sky_t_re.shape[4]))
    g_ae_re = np.empty((2, dim_ae))
    g_ae_im = np.empty((2, dim_ae))
    g_t_re = np.empty((1, dim_t))
    g_t_im = np.empty((1, dim_t))
    hp = np.empty(n_modes)
    hx = np.empty(n_modes)
    ph_re = np.empty(n_modes)
    ph_im = np.empty(n_modes)
    n_iota = iota_axis.size
    diota = iota_axis[1] - iota_axis[0]
    for d in range(n_draws):
        e = event[d]
        if math.isnan(prep_ae[e, 0]):
            out_tot[d] = np.nan
            out_mem[d] = np.nan
            continue
        # direction and polarization basis in the reference constellation's frame
        _interp_rotation(rot_times, rotations, period, t_c[d], rot)
        cl, sl, cb, sb = math.cos(lon[d]), math.sin(lon[d]), math.cos(lat[d]), math.sin(lat[d])
        k0, k1, k2 = -cb * cl, -cb * sl, -sb
        u0, u1, u2 = sl, -cl, 0.0
        kr0 = rot[0, 0] * k0 + rot[1, 0] * k1 + rot[2, 0] * k2
        kr1 = rot[0, 1] * k0 + rot[1, 1] * k1 + rot[2, 1] * k2
        kr2 = rot[0, 2] * k0 + rot[1, 2] * k1 + rot[2, 2] * k2
        ur0 = rot[0, 0] * u0 + rot[1, 0] * u1 + rot[2, 0] * u2
        ur1 = rot[0, 1] * u0 + rot[1, 1] * u1 + rot[2, 1] * u2
        ur2 = rot[0, 2] * u0 + rot[1, 2] * u1 + rot[2, 2] * u2
        lat_r = math.asin(min(1.0, max(-1.0, -kr2)))
        lon_r = math.atan2(-kr1, -kr0)
        if lon_r < 0.0:
            lon_r += 2.0 * math.pi
        clr, slr, sbr, cbr = math.cos(lon_r), math.sin(lon_r), math.sin(lat_r), math.cos(lat_r)
        along_u = ur0 * slr - ur1 * clr
        along_v = -ur0 * sbr * clr - ur1 * sbr * slr + ur2 * cbr
        delta = math.atan2(along_v, along_u)
        _sky_lookup(sky_ae_re, sky_ae_im, dlon, lat0, dlat, lon_r, lat_r, u_ae_re, u_ae_im)
        _sky_lookup(sky_t_re, sky_t_im, dlon, lat0, dlat, lon_r, lat_r, u_t_re, u_t_im)
        c2 = math.cos(2.0 * (psi[d] + delta))
        s2 = math.sin(2.0 * (psi[d] + delta))
        # harmonics of the inclination (linear interpolation of a fine table)
        x = inclination[d] / diota
        i = int(math.floor(x))
        if i > n_iota - 2:
            i = n_iota - 2
        fr = x - i
        phi_obs = 0.5 * math.pi - phase[d]
        for j in range(n_modes):
            hp[j] = (1.0 - fr) * harm_p[j, i] + fr * harm_p[j, i + 1]
            hx[j] = (1.0 - fr) * harm_x[j, i] + fr * harm_x[j, i + 1]
            ph_re[j] = math.cos(mode_m[j] * phi_obs)
            ph_im[j] = -math.sin(mode_m[j] * phi_obs)
        # gamma_{jn} = e^{-i m phi'} (U~+_n P_j + i U~x_n X_j), for A, E and T
        for c in range(2):
            for s in range(dim_ae):
                j = slot_mode_ae[s]
                r = slot_rank_ae[s]
                up_re = c2 * u_ae_re[c, 0, r] + s2 * u_ae_re[c, 1, r]
                up_im = c2 * u_ae_im[c, 0, r] + s2 * u_ae_im[c, 1, r]
                ux_re = -s2 * u_ae_re[c, 0, r] + c2 * u_ae_re[c, 1, r]
                ux_im = -s2 * u_ae_im[c, 0, r] + c2 * u_ae_im[c, 1, r]
                a_re = up_re * hp[j] - ux_im * hx[j]
                a_im = up_im * hp[j] + ux_re * hx[j]
                g_ae_re[c, s] = ph_re[j] * a_re - ph_im[j] * a_im
                g_ae_im[c, s] = ph_re[j] * a_im + ph_im[j] * a_re
        for s in range(dim_t):
            j = slot_mode_t[s]
            r = slot_rank_t[s]
            up_re = c2 * u_t_re[0, 0, r] + s2 * u_t_re[0, 1, r]
            up_im = c2 * u_t_im[0, 0, r] + s2 * u_t_im[0, 1, r]
            ux_re = -s2 * u_t_re[0, 0, r] + c2 * u_t_re[0, 1, r]
            ux_im = -s2 * u_t_im[0, 0, r] + c2 * u_t_im[0, 1, r]
            a_re = up_re * hp[j] - ux_im * hx[j]
            a_im = up_im * hp[j] + ux_re * hx[j]
            g_t_re[0, s] = ph_re[j] * a_re - ph_im[j] * a_im
            g_t_im[0, s] = ph_re[j] * a_im + ph_im[j] * a_re
        tot_ae, mem_ae_v = _quadratic(prep_ae[e], g_ae_re, g_ae_im, dim_ae, mem_ae, 2)
        tot_t, mem_t_v = _quadratic(prep_t[e], g_t_re, g_t_im, dim_t, mem_t, 1)
        inv_d2 = 1.0 / (distance[d] * distance[d])
        out_tot[d] = math.sqrt(max(tot_ae + tot_t, 0.0) * inv_d2)
        out_mem[d] = math.sqrt(max(mem_ae_v + mem_t_v, 0.0) * inv_d2)
