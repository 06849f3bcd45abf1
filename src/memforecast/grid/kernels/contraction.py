"""Stage 2 of the grid lookup: the draws of prepared events, contracted with their Gram matrices.

:func:`evaluate_draws` takes the draws grouped by event (:func:`draw_order`) in runs of at
most :data:`~memforecast.grid.kernels.blocks.DRAW_BLOCK` (:func:`draw_blocks`), computes each
run's coefficient vectors with the steps of :mod:`memforecast.grid.kernels.blocks`, and
contracts them with the event's packed Gram matrices in one pass (:func:`hermitian_forms`;
docs/grid.md §7).  Re-exported by :mod:`memforecast.grid.kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..jit import NOALIAS, prefer_wide_vectors
from ..layout import packed_row_start
from .blocks import (DRAW_BLOCK, _block_coefficients, _block_geometry, _block_mode_factors, _block_sky,
                     _outside)

#: Columns of the A/E and T coefficient matrices: channel ``c`` of draw ``b`` is column
#: ``c * DRAW_BLOCK + b``. The forms always contract every column (a partial block's last columns
#: hold an earlier block's numbers and are not read back), so that numba compiles them for a
#: fixed, known width (:func:`hermitian_forms` takes it as a literal).
AE_COLUMNS = 2 * DRAW_BLOCK
T_COLUMNS = DRAW_BLOCK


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
