"""Stage 1 of the grid lookup: each event's packed Gram matrices, interpolated from the tables.

:func:`prepare_events` (and :func:`grid_status`, which only locates) read the
:class:`~memforecast.grid.kernels.IntrinsicTables` of a grid: a 4-node Lagrange cubic along
(ln q, u1, u2) times linear weights in log10 M for the normalised matrices, and the
per-mode log powers restored on top (docs/grid.md §6). :func:`_prepare_range` is the loop
itself, also run by the one-shot path (:mod:`memforecast.grid.kernels.oneshot`).
Re-exported by :mod:`memforecast.grid.kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..jit import NOALIAS, prefer_wide_vectors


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

