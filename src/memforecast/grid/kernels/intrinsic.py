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


@numba.njit(cache=True)
def cell_order(tables, log_mass, log_q, chi1, chi2):
    """The events in grid-cell order: the permutation that :func:`prepare_events` runs them in.

    A stable counting sort (O(n + cells)) on the cell (iq, i1, i2, im) of each event,
    lexicographic with the mass innermost (the tables' own order, shape (n_q, n_c1, n_c2,
    n_mass, P)): consecutive events then read the same stencil rows, or rows next to them, so
    the 4 x 4 x 4 x 2 rows of an event (~620 KiB) come from cache instead of memory
    (docs/performance.md, "Stage 1 in cell order"). Events outside the grid come last.
    Each event's arithmetic does not depend on its place, so the results are the same bits.
    """
    n = log_mass.size
    n_m = tables.ax_mass.size - 1
    n_1 = tables.ax_c1.size - 1
    n_2 = tables.ax_c2.size - 1
    n_cells = (tables.ax_q.size - 1) * n_1 * n_2 * n_m
    key = np.empty(n, dtype=np.int64)
    start = np.zeros(n_cells + 2, dtype=np.int64)
    for e in range(n):
        bad, im, _, iq, _, i1, _, i2, _ = _status(tables, log_mass[e], log_q[e], chi1[e], chi2[e])
        key[e] = n_cells if bad else ((iq * n_1 + i1) * n_2 + i2) * n_m + im
        start[key[e] + 1] += 1
    for c in range(n_cells + 1):
        start[c + 1] += start[c]
    order = np.empty(n, dtype=np.int64)
    for e in range(n):
        order[start[key[e]]] = e
        start[key[e]] += 1
    return order


@numba.njit(cache=True, nogil=True)
def prepare_events(tables, log_mass, log_q, chi1, chi2, order, out_ae, out_t, status, first, last):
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
    event lies outside; its outputs are NaN.  Runs over the events ``order[i]``,
    ``first <= i < last`` (``order`` from :func:`cell_order`, or empty for the events
    ``first <= e < last`` in turn), without the GIL (threads take disjoint ranges); event
    ``e``'s results go to row ``e`` whatever its place in ``order``.
    """
    prefer_wide_vectors()
    _prepare_range(tables, log_mass, log_q, chi1, chi2, order, out_ae, out_t, status, first, last, 0)


@numba.njit(cache=True, **NOALIAS)
def _add_rows(dst, table, rows, weights, n_rows):
    """``dst[k] += weights[r] * table[rows[r], k]`` for ``r = 0 .. n_rows - 1`` in turn, float64.

    Eight rows (then four, then one) go into each pass over ``dst``: ``dst[k] + w0 s0[k] +
    w1 s1[k] + ...`` is evaluated left to right, each product and sum rounded on its own (no
    fused multiply-add), so every ``dst[k]`` gets the additions of the row-by-row loop in the
    same order: the same bits, with one load and store of ``dst[k]`` per eight rows instead
    of per row (1.5x on table rows in cache; docs/performance.md).
    """
    width = dst.size
    r = 0
    while r + 8 <= n_rows:
        s0, s1, s2, s3 = table[rows[r]], table[rows[r + 1]], table[rows[r + 2]], table[rows[r + 3]]
        s4, s5, s6, s7 = table[rows[r + 4]], table[rows[r + 5]], table[rows[r + 6]], table[rows[r + 7]]
        w0, w1, w2, w3 = weights[r], weights[r + 1], weights[r + 2], weights[r + 3]
        w4, w5, w6, w7 = weights[r + 4], weights[r + 5], weights[r + 6], weights[r + 7]
        for k in range(width):
            dst[k] = (dst[k] + w0 * s0[k] + w1 * s1[k] + w2 * s2[k] + w3 * s3[k] + w4 * s4[k] + w5 * s5[k]
                      + w6 * s6[k] + w7 * s7[k])
        r += 8
    while r + 4 <= n_rows:
        s0, s1, s2, s3 = table[rows[r]], table[rows[r + 1]], table[rows[r + 2]], table[rows[r + 3]]
        w0, w1, w2, w3 = weights[r], weights[r + 1], weights[r + 2], weights[r + 3]
        for k in range(width):
            dst[k] = dst[k] + w0 * s0[k] + w1 * s1[k] + w2 * s2[k] + w3 * s3[k]
        r += 4
    while r < n_rows:
        s0 = table[rows[r]]
        w0 = weights[r]
        for k in range(width):
            dst[k] = dst[k] + w0 * s0[k]
        r += 1


#: Events of one cell summed in one pass over their shared table rows (:func:`_add_rows_shared`).
GROUP = 4


@numba.njit(cache=True, **NOALIAS)
def _add_rows_shared(dst, n_events, table, rows, weights, n_rows):
    """:func:`_add_rows` for ``n_events`` (2 or 4) events that sum the same rows: ``dst[e, k] += weights[e, r] *
    table[rows[r], k]``, rows in turn.

    Each row's entry is read (and widened to float64) once for all the events; four rows go into
    each pass, then one, each event's sum evaluated left to right as in :func:`_add_rows`: every
    ``dst[e, k]`` gets the same additions in the same order, the same bits.
    """
    width = dst.shape[1]
    r = 0
    if n_events == 4:
        d0, d1, d2, d3 = dst[0], dst[1], dst[2], dst[3]
        while r + 4 <= n_rows:
            s0, s1, s2, s3 = table[rows[r]], table[rows[r + 1]], table[rows[r + 2]], table[rows[r + 3]]
            a0, a1, a2, a3 = weights[0, r], weights[0, r + 1], weights[0, r + 2], weights[0, r + 3]
            b0, b1, b2, b3 = weights[1, r], weights[1, r + 1], weights[1, r + 2], weights[1, r + 3]
            c0, c1, c2, c3 = weights[2, r], weights[2, r + 1], weights[2, r + 2], weights[2, r + 3]
            e0, e1, e2, e3 = weights[3, r], weights[3, r + 1], weights[3, r + 2], weights[3, r + 3]
            for k in range(width):
                v0, v1, v2, v3 = np.float64(s0[k]), np.float64(s1[k]), np.float64(s2[k]), np.float64(s3[k])
                d0[k] = d0[k] + a0 * v0 + a1 * v1 + a2 * v2 + a3 * v3
                d1[k] = d1[k] + b0 * v0 + b1 * v1 + b2 * v2 + b3 * v3
                d2[k] = d2[k] + c0 * v0 + c1 * v1 + c2 * v2 + c3 * v3
                d3[k] = d3[k] + e0 * v0 + e1 * v1 + e2 * v2 + e3 * v3
            r += 4
        while r < n_rows:
            s0 = table[rows[r]]
            a0, b0, c0, e0 = weights[0, r], weights[1, r], weights[2, r], weights[3, r]
            for k in range(width):
                v0 = np.float64(s0[k])
                d0[k] = d0[k] + a0 * v0
                d1[k] = d1[k] + b0 * v0
                d2[k] = d2[k] + c0 * v0
                d3[k] = d3[k] + e0 * v0
            r += 1
    else:
        d0, d1 = dst[0], dst[1]
        while r + 4 <= n_rows:
            s0, s1, s2, s3 = table[rows[r]], table[rows[r + 1]], table[rows[r + 2]], table[rows[r + 3]]
            a0, a1, a2, a3 = weights[0, r], weights[0, r + 1], weights[0, r + 2], weights[0, r + 3]
            b0, b1, b2, b3 = weights[1, r], weights[1, r + 1], weights[1, r + 2], weights[1, r + 3]
            for k in range(width):
                v0, v1, v2, v3 = np.float64(s0[k]), np.float64(s1[k]), np.float64(s2[k]), np.float64(s3[k])
                d0[k] = d0[k] + a0 * v0 + a1 * v1 + a2 * v2 + a3 * v3
                d1[k] = d1[k] + b0 * v0 + b1 * v1 + b2 * v2 + b3 * v3
            r += 4
        while r < n_rows:
            s0 = table[rows[r]]
            a0, b0 = weights[0, r], weights[1, r]
            for k in range(width):
                v0 = np.float64(s0[k])
                d0[k] = d0[k] + a0 * v0
                d1[k] = d1[k] + b0 * v0
            r += 1


@numba.njit(cache=True, **NOALIAS)
def _sum_group(dst, n_events, table, rows, weights, n_rows):
    """The sums of :func:`_add_rows` for the ``n_events`` (1 to :data:`GROUP`) events of ``dst``, rows shared."""
    dst[:n_events] = 0.0
    done = 0
    while n_events - done >= 2:
        take = 4 if n_events - done >= 4 else 2
        _add_rows_shared(dst[done:done + take], take, table, rows, weights[done:done + take], n_rows)
        done += take
    if done < n_events:
        _add_rows(dst[done], table, rows, weights[done], n_rows)


@numba.njit(cache=True, **NOALIAS)
def _event_weights(tables, log_mass, log_q, chi1, chi2, e, im, fm, iq, fq, i1, f1, i2, f2, stencil, weight, norm,
                   scratch_index, scratch_weight):
    """One event's stencil rows and their weights (in summing order), and its interpolated log powers ``norm``.

    Returns the number of rows (those of weight exactly 0 are left out, as the row-by-row loop skipped them).
    """
    log_norm = tables.log_norm
    n_c1_nodes, n_c2_nodes, n_mass_nodes = tables.table_ae.shape[1], tables.table_ae.shape[2], tables.table_ae.shape[3]
    n_modes = log_norm.shape[4]
    cubic_norm = tables.cubic_norm
    mass_index, q_index, c1_index, c2_index = (scratch_index[0], scratch_index[1], scratch_index[2],
                                               scratch_index[3])
    mass_weight, q_weight, c1_weight, c2_weight = (scratch_weight[0], scratch_weight[1], scratch_weight[2],
                                                   scratch_weight[3])
    norm[:] = 0.0
    n_mass = _cubic_weights(tables.ax_mass, im, log_mass[e], mass_index, mass_weight)
    n_q = _cubic_weights(tables.ax_q, iq, log_q[e], q_index, q_weight)
    n_c1 = _cubic_weights(tables.ax_c1, i1, chi1[e], c1_index, c1_weight)
    n_c2 = _cubic_weights(tables.ax_c2, i2, chi2[e], c2_index, c2_weight)
    n_rows = 0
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
                    stencil[n_rows] = ((a * n_c1_nodes + b) * n_c2_nodes + c) * n_mass_nodes + im + dm
                    weight[n_rows] = wl
                    n_rows += 1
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
    return n_rows


@numba.njit(cache=True, **NOALIAS)
def _finish_group(tables, n_events, dst_ae, dst_t, norm, rows_out, amplitude, out_ae, out_t):
    """Each event's power restored on its sums (``sqrt(N_a N_b)`` per entry), rounded into its output row."""
    pair_ae, pair_t = tables.pair_ae, tables.pair_t
    for s in range(n_events):
        for j in range(norm.shape[1]):
            amplitude[j] = math.exp(0.5 * norm[s, j])
        row = rows_out[s]
        for k in range(dst_ae.shape[1]):
            out_ae[row, k] = dst_ae[s, k] * (amplitude[pair_ae[k, 0]] * amplitude[pair_ae[k, 1]])
        for k in range(dst_t.shape[1]):
            out_t[row, k] = dst_t[s, k] * (amplitude[pair_t[k, 0]] * amplitude[pair_t[k, 1]])


@numba.njit(cache=True, **NOALIAS)
def _prepare_range(tables, log_mass, log_q, chi1, chi2, order, out_ae, out_t, status, first, last, out_first):
    """:func:`prepare_events` of events ``order[i]`` (or ``i``, if ``order`` is empty), ``first <= i < last``;
    event ``e`` into row ``e - out_first`` of the outputs.

    Up to :data:`GROUP` consecutive events that sum the same stencil rows (in cell order, the
    events of one cell) are summed together (:func:`_sum_group`): each row is read once for all.
    """
    prefer_wide_vectors()
    table_ae, table_t = tables.table_ae, tables.table_t
    p_ae = table_ae.shape[4]
    p_t = table_t.shape[4]
    rows_ae = table_ae.reshape((table_ae.size // p_ae, p_ae))
    rows_t = table_t.reshape((table_t.size // p_t, p_t))
    n_modes = tables.log_norm.shape[4]
    norm = np.empty((GROUP, n_modes))
    amplitude = np.empty(n_modes)
    scratch_index = np.empty((4, 4), dtype=np.int64)
    scratch_weight = np.empty((4, 4))
    dst_ae = np.empty((GROUP, p_ae))
    dst_t = np.empty((GROUP, p_t))
    stencil = np.empty((GROUP, 128), dtype=np.int64)
    weight = np.empty((GROUP, 128))
    n_rows = np.zeros(GROUP, dtype=np.int64)
    rows_out = np.empty(GROUP, dtype=np.int64)
    ordered = order.size > 0
    n_group = 0
    for i in range(first, last):
        e = order[i] if ordered else i
        bad, im, fm, iq, fq, i1, f1, i2, f2 = _status(tables, log_mass[e], log_q[e], chi1[e], chi2[e])
        status[e] = bad
        if bad:
            out_ae[e - out_first, :] = np.nan
            out_t[e - out_first, :] = np.nan
            continue
        s = n_group
        n_rows[s] = _event_weights(tables, log_mass, log_q, chi1, chi2, e, im, fm, iq, fq, i1, f1, i2, f2,
                                   stencil[s], weight[s], norm[s], scratch_index, scratch_weight)
        rows_out[s] = e - out_first
        same = s == 0 or n_rows[s] == n_rows[0]
        if same and s > 0:
            for r in range(n_rows[0]):
                if stencil[s, r] != stencil[0, r]:
                    same = False
                    break
        if same:
            n_group += 1
        else:
            # another stencil: the group so far is summed, and this event starts the next one
            _sum_and_finish(tables, n_group, rows_ae, rows_t, stencil[0], weight, n_rows[0], dst_ae, dst_t, norm,
                            rows_out, amplitude, out_ae, out_t)
            n_rows[0] = n_rows[s]
            stencil[0, :n_rows[s]] = stencil[s, :n_rows[s]]
            weight[0, :n_rows[s]] = weight[s, :n_rows[s]]
            norm[0] = norm[s]
            rows_out[0] = rows_out[s]
            n_group = 1
        if n_group == GROUP:
            _sum_and_finish(tables, n_group, rows_ae, rows_t, stencil[0], weight, n_rows[0], dst_ae, dst_t, norm,
                            rows_out, amplitude, out_ae, out_t)
            n_group = 0
    if n_group:
        _sum_and_finish(tables, n_group, rows_ae, rows_t, stencil[0], weight, n_rows[0], dst_ae, dst_t, norm,
                        rows_out, amplitude, out_ae, out_t)


@numba.njit(cache=True, **NOALIAS)
def _sum_and_finish(tables, n_events, rows_ae, rows_t, stencil, weight, n_rows, dst_ae, dst_t, norm, rows_out,
                    amplitude, out_ae, out_t):
    """A group's sums (:func:`_sum_group`, both tables), then its outputs (:func:`_finish_group`)."""
    _sum_group(dst_ae, n_events, rows_ae, stencil, weight, n_rows)
    _sum_group(dst_t, n_events, rows_t, stencil, weight, n_rows)
    _finish_group(tables, n_events, dst_ae, dst_t, norm, rows_out, amplitude, out_ae, out_t)
