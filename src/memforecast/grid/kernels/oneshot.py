"""The one-shot path of the grid lookup: one draw per event, stage 1 and stage 2 in one pass.

:func:`snr_events` interpolates the Gram matrices of :data:`~memforecast.grid.kernels.blocks.DRAW_BLOCK`
events at a time (stage 1's loop, :func:`~memforecast.grid.kernels.intrinsic._prepare_range`), turns them
so that entry ``k`` of every event is one row (:func:`_transpose_rows`), and runs the events' draws
side by side through the steps of :mod:`memforecast.grid.kernels.blocks`, each with its own Q
(:func:`hermitian_forms_per_draw`): each draw's numbers are those of the two stages run one after
the other, bit for bit (docs/grid.md §7, docs/performance.md).  Re-exported by
:mod:`memforecast.grid.kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..jit import NOALIAS, TILE, fma, prefer_wide_vectors, transpose_tile
from ..layout import packed_row_start
from .blocks import (DRAW_BLOCK, _block_coefficients, _block_geometry, _block_mode_factors, _block_sky,
                     _outside)
from .intrinsic import _prepare_range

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
    in_turn = np.empty(0, dtype=np.int64)  # no order: the events start .. stop - 1 in turn
    invalid = 0
    for start in range(first, last, DRAW_BLOCK):
        stop = min(start + DRAW_BLOCK, last)
        n = stop - start
        _prepare_range(intrinsic, log_mass, log_q, chi1, chi2, in_turn, q_ae, q_t, status, start, stop, start)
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
