"""The stage-2 kernel against the previous one, thread-count independence, and its building blocks."""

import math

import numpy as np
import pytest

from memforecast.constants import YEAR_S
from memforecast.grid import kernels, layout, load_grid, reference, set_threads
from memforecast.grid.interp import default_grid_path

pytestmark = [pytest.mark.skipif(not __import__("os").path.isfile(default_grid_path()),
                                 reason="the shipped default grid is missing"),
              pytest.mark.stored_values]   # bits of the kernels: rerun on the generic x86-64-v3 target


@pytest.fixture(scope="module")
def grid():
    return load_grid()


def random_draws(rng, n, n_events):
    return (np.sort(rng.integers(0, n_events, n)),
            dict(distance_mpc=10 ** rng.uniform(3, 5, n), inclination=np.arccos(rng.uniform(-1, 1, n)),
                 phase=rng.uniform(0, 2 * math.pi, n), psi=rng.uniform(0, math.pi, n),
                 ecliptic_longitude=rng.uniform(0, 2 * math.pi, n),
                 ecliptic_latitude=np.arcsin(rng.uniform(-1, 1, n)), t_c=rng.uniform(0, 10 * YEAR_S, n)))


@pytest.fixture(scope="module")
def prepared_draws(grid):
    rng = np.random.default_rng(11)
    n_events = 60
    lo, hi = grid.log10_mass[0], grid.log10_mass[-1]
    mass = 10 ** rng.uniform(lo - 0.3, hi, n_events)  # some below the grid: NaN events
    prepared = grid.prepare(mass, rng.uniform(1, 8, n_events), rng.uniform(-0.8, 0.8, n_events),
                            rng.uniform(-0.8, 0.8, n_events), warn=False)
    event, extrinsic = random_draws(rng, 5000, n_events)
    return prepared, event, extrinsic


def test_blocked_hermitian_kernel_agrees_with_the_previous_kernel(grid, prepared_draws):
    prepared, event, extrinsic = prepared_draws
    tot, mem = grid.evaluate(prepared, event, **extrinsic)
    ref_tot, ref_mem = reference.evaluate(grid, prepared, event, **extrinsic)
    outside = prepared.status[event] != 0
    assert outside.any() and (~outside).any()
    assert np.isnan(tot[outside]).all() and np.isnan(ref_tot[outside]).all()
    # float32 sums in another order: a few 1e-7 of the SNR, nothing more
    assert np.max(np.abs(tot[~outside] / ref_tot[~outside] - 1)) < 3e-6
    assert np.max(np.abs(mem[~outside] / ref_mem[~outside] - 1)) < 3e-6


def test_results_do_not_depend_on_threads_or_draw_order(grid, prepared_draws):
    prepared, event, extrinsic = prepared_draws
    rng = np.random.default_rng(3)
    try:
        set_threads(1)
        one = grid.evaluate(prepared, event, **extrinsic)
        prepared_one = grid.prepare(1e6 * rng.uniform(0.5, 2, 300), 2.0, 0.1, -0.2)
        set_threads(2)
        two = grid.evaluate(prepared, event, **extrinsic)
        prepared_two = grid.prepare(1e6 * np.random.default_rng(3).uniform(0.5, 2, 300), 2.0, 0.1, -0.2)
    finally:
        set_threads(None)
    assert np.array_equal(one[0], two[0], equal_nan=True) and np.array_equal(one[1], two[1], equal_nan=True)
    assert np.array_equal(prepared_one.gram_ae, prepared_two.gram_ae)
    order = np.random.default_rng(5).permutation(event.size)
    shuffled = grid.evaluate(prepared, event[order], **{k: v[order] for k, v in extrinsic.items()})
    assert np.array_equal(shuffled[0], one[0][order], equal_nan=True)


def test_evaluate_takes_views_copies_and_scalars_alike_and_rejects_any_bad_value(grid, prepared_draws):
    from memforecast.errors import InputError

    prepared, event, extrinsic = prepared_draws
    plain = grid.evaluate(prepared, event, **extrinsic)
    frozen = {k: v.copy() for k, v in extrinsic.items()}
    for v in frozen.values():
        v.flags.writeable = False
    strided = {k: np.repeat(v, 2)[::2] for k, v in extrinsic.items()}
    for other in (grid.evaluate(prepared, event, **frozen), grid.evaluate(prepared, event, **strided)):
        assert np.array_equal(other[0], plain[0], equal_nan=True) and np.array_equal(other[1], plain[1], equal_nan=True)
    scalar = grid.evaluate(prepared, event[:7], **{**{k: v[:7] for k, v in extrinsic.items()}, "psi": 0.3})
    one_by_one = [grid.evaluate(prepared, event[i], **{**{k: v[i] for k, v in extrinsic.items()}, "psi": 0.3})
                  for i in range(7)]
    assert np.allclose(scalar[0], [t for t, _ in one_by_one], equal_nan=True, rtol=0)
    for name, bad, message in (("distance_mpc", np.nan, "not a finite number"), ("distance_mpc", -1.0, "> 0 Mpc"),
                               ("inclination", 3.5, r"\[0, pi\]"), ("inclination", np.inf, "not a finite"),
                               ("ecliptic_latitude", 1.6, r"\[-pi/2, pi/2\]"), ("phase", np.nan, "phase=.*not a finite"),
                               ("psi", -np.inf, "psi=.*not a finite"), ("ecliptic_longitude", np.nan, "longitude"),
                               ("t_c", np.inf, "t_c=.*not a finite")):
        outside = np.flatnonzero(prepared.status[event] != 0)  # a draw of an event outside the grid: checked too
        for where in (event.size // 2, outside[outside.size // 2], event.size - 1):
            values = extrinsic[name].copy()
            values[where] = bad  # one bad value in a large array
            with pytest.raises(InputError, match=message) as caught:
                grid.evaluate(prepared, event, **{**extrinsic, name: values})
            assert f"element {where} = " in str(caught.value)  # the message points at the value
            order = np.random.default_rng(9).permutation(event.size)  # and in draws out of event order
            with pytest.raises(InputError, match=message):
                grid.evaluate(prepared, event[order], **{k: v[order] for k, v in {**extrinsic, name: values}.items()})


def test_closed_bounds_are_the_parameter_ranges():
    from memforecast.physics.params import FINITE_PARAMETERS, PARAMETER_RANGES, closed_bounds, in_range

    for name in list(PARAMETER_RANGES) + list(FINITE_PARAMETERS):
        low, high = closed_bounds(name)
        with np.errstate(over="ignore"):  # one float past the largest finite one is inf
            beyond = (np.nextafter(low, -np.inf), np.nextafter(high, np.inf))
        for x in (low, high, *beyond, 0.0, 1.0, -1.0, 3.2, 1e300, np.nan, np.inf, -np.inf):
            allowed = bool(np.isfinite(x)) and (name not in PARAMETER_RANGES or bool(in_range(name, x)))
            assert (low <= x <= high) == allowed, (name, x)


def test_polynomial_sincos_and_atan2_match_libm():
    x = np.concatenate([np.linspace(-8, 8, 20001), [0.0, math.pi / 4, math.pi / 2, math.pi, 2 * math.pi]])
    for v in x:
        s, c = kernels._sincos(v)
        assert abs(s - math.sin(v)) < 4e-16 and abs(c - math.cos(v)) < 4e-16
    rng = np.random.default_rng(0)
    for y, xx in list(rng.normal(size=(5000, 2))) + [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (1.0, 1.0)]:
        assert abs(kernels._atan2(y, xx) - math.atan2(y, xx)) < 2e-15
    assert kernels._atan2(-0.0, -1.0) == math.pi  # the range is (-pi, pi]: no signed zero


def test_counting_sort_order_is_the_stable_argsort_and_blocks_follow_it():
    rng = np.random.default_rng(6)
    for n_events, n in ((1, 50), (7, 1000), (300, 20000)):
        event = rng.integers(0, n_events, n)
        order = kernels.draw_order(event, n_events)
        assert np.array_equal(order, np.argsort(event, kind="stable"))
        blocks = kernels.draw_blocks(event, kernels.DRAW_BLOCK, order)
        assert np.array_equal(blocks, kernels.draw_blocks(event[order], kernels.DRAW_BLOCK, None))
        runs = np.diff(blocks)
        assert runs.max() <= kernels.DRAW_BLOCK and runs.sum() == n
        sorted_event = event[order]
        assert all(np.all(sorted_event[a:b] == sorted_event[a]) for a, b in zip(blocks[:-1], blocks[1:]))


def test_vector_transpose_moves_every_tile_exactly():
    import numba

    from memforecast.grid.jit import TILE, transpose_tile

    @numba.njit
    def transpose_tiles(src, dst, tiles):
        for t in range(tiles.shape[0]):
            transpose_tile(src, tiles[t, 0], tiles[t, 1], dst)

    rng = np.random.default_rng(4)
    src = rng.normal(size=(3 * TILE, 5 * TILE)).astype(np.float32)
    every = np.array([(r, c) for r in range(0, src.shape[0], TILE) for c in range(0, src.shape[1], TILE)])
    dst = np.zeros(src.shape[::-1], dtype=np.float32)
    transpose_tiles(src, dst, every)
    assert np.array_equal(dst, src.T)
    one = np.full(src.shape[::-1], -1.0, dtype=np.float32)  # one tile away from the corner: the rest untouched
    transpose_tiles(src, one, np.array([(TILE, 2 * TILE)]))
    expected = np.full(src.shape[::-1], -1.0, dtype=np.float32)
    expected[2 * TILE:3 * TILE, TILE:2 * TILE] = src[TILE:2 * TILE, 2 * TILE:3 * TILE].T
    assert np.array_equal(one, expected)


def test_cell_wrap_is_the_modulo_for_every_index():
    for n in (1, 7, 96, 4096):
        for i in list(range(-3 * n, 3 * n)) + [-2**63, 2**63 - 1, -2**40, 2**40]:
            assert kernels._wrap(i, n) == i % n


def test_sky_cell_wraps_longitude_without_division():
    n_lon, n_lat = 96, 49
    dlon, lat0, dlat = 2 * math.pi / n_lon, -math.pi / 2, math.pi / (n_lat - 1)
    for lon in (0.0, 1e-17, 0.5 * dlon, 2 * math.pi - 0.5 * dlon, np.nextafter(2 * math.pi, 0), 2 * math.pi,
                -0.5 * dlon, 2 * math.pi + 0.5 * dlon):
        i0, i1, j, w00, w10, w01, w11 = kernels.sky_cell(dlon, lat0, dlat, n_lon, n_lat, lon, 0.1)
        x = lon / dlon
        assert i0 == math.floor(x) % n_lon and i1 == (i0 + 1) % n_lon  # the periodic neighbours
        assert math.isclose(w10 + w11, x - math.floor(x), abs_tol=1e-12)
        assert math.isclose(w00 + w10 + w01 + w11, 1.0)


def test_one_packed_index_for_the_kernels_and_the_tests():
    rng = np.random.default_rng(1)
    h = rng.normal(size=(7, 7)) + 1j * rng.normal(size=(7, 7))
    h = h + h.conj().T
    packed = layout.pack_hermitian(h)
    full = layout.unpack_hermitian(packed, 7)
    columns = reference.column_layout(packed[None].astype(np.float32), 7)[0]  # (7, 2 pad), column j = Q[:, j]
    pad = columns.shape[1] // 2
    assert np.allclose(columns[:, :7].T + 1j * columns[:, pad:pad + 7].T, full, rtol=1e-6)
    for i in range(7):
        for j in range(i, 7):
            assert packed[layout.packed_index(i, j, 7)] == h[i, j].real


def test_hermitian_forms_against_dense_algebra():
    rng = np.random.default_rng(2)
    dim, memory_start = 9, 6
    h = rng.normal(size=(dim, dim)) + 1j * rng.normal(size=(dim, dim))
    h = (h @ h.conj().T).astype(np.complex64)
    packed = layout.pack_hermitian(h).astype(np.float32)
    width = 2 * kernels.DRAW_BLOCK
    g = (rng.normal(size=(dim, width)) + 1j * rng.normal(size=(dim, width))).astype(np.complex64)
    scratch = [np.empty(width, dtype=np.float32) for _ in range(4)]
    kernels.hermitian_forms(packed, dim, memory_start, np.ascontiguousarray(g.real), np.ascontiguousarray(g.imag), width,
                            *scratch)
    expected = np.einsum("ic,ij,jc->c", g.conj(), h, g).real
    expected_mem = np.einsum("ic,ij,jc->c", g[memory_start:].conj(), h[memory_start:, memory_start:],
                             g[memory_start:]).real
    assert np.allclose(scratch[2], expected, rtol=1e-5) and np.allclose(scratch[3], expected_mem, rtol=1e-5)


def test_locate_agrees_with_prepare(grid):
    rng = np.random.default_rng(8)
    args = (10 ** rng.uniform(3, 9.5, 400), rng.uniform(0.5, 12, 400), rng.uniform(-1, 1, 400), rng.uniform(-1, 1, 400))
    assert np.array_equal(grid.locate(*args), grid.prepare(*args, warn=False).status)


def test_one_shot_pass_gives_the_two_stage_bits_on_the_default_grid(grid):
    """SNRGrid.snr's single pass (kernels.snr_events) against prepare + evaluate block by block
    (reference.snr_blocks), bit for bit, with events outside the grid and a partial last block."""
    rng = np.random.default_rng(8)
    n = 1000
    lo, hi = grid.log10_mass[0], grid.log10_mass[-1]
    args = (10 ** rng.uniform(lo - 0.2, hi, n), rng.uniform(1, 12, n), rng.uniform(-0.9, 0.9, n),
            rng.uniform(-0.9, 0.9, n), 10 ** rng.uniform(0, 5, n), np.arccos(rng.uniform(-1, 1, n)),
            rng.uniform(0, 2 * math.pi, n), rng.uniform(0, math.pi, n), rng.uniform(0, 2 * math.pi, n),
            np.arcsin(rng.uniform(-1, 1, n)), rng.uniform(0, 10 * YEAR_S, n))
    with pytest.warns(Warning):
        tot, mem = grid.snr(*args)
    ref_tot, ref_mem = reference.snr_blocks(grid, *args)
    assert 0 < np.isnan(tot).sum() < n // 2
    assert np.array_equal(tot, ref_tot, equal_nan=True) and np.array_equal(mem, ref_mem, equal_nan=True)
    with pytest.raises(__import__("memforecast").errors.InputError, match="inclination"):
        grid.snr(*args[:5], np.full(n, 4.0), *args[6:])


def _lagrange(axis, x, cubic):
    """Nodes and weights of the interpolation along one axis (2 linear, up to 4 Lagrange nodes)."""
    i = int(np.clip(np.searchsorted(axis, x, side="right") - 1, 0, axis.size - 2))
    if not cubic:
        f = (x - axis[i]) / (axis[i + 1] - axis[i])
        return [i, i + 1], [1.0 - f, f]
    nodes = list(range(max(i - 1, 0), min(i + 2, axis.size - 1) + 1))
    weights = [np.prod([(x - axis[b]) / (axis[a] - axis[b]) for b in nodes if b != a]) for a in nodes]
    return nodes, weights


def test_stage_one_interpolation_against_a_direct_tensor_product(grid):
    """prepare_events against a plain tensor-product interpolation written out here: the normalised
    matrices cubic along ln q, u1, u2 and linear in log10 M, each mode's log power cubic in log10 M
    and, for the memory and the even-m modes, cubic along ln q, u1, u2 too; the odd-m modes'
    multilinear there. Cubic weights reproduce a cubic exactly, so the test also checks that the
    kernel uses all the nodes it should."""
    import itertools

    tables = grid.intrinsic_tables
    axes = (tables.ax_q, tables.ax_c1, tables.ax_c2, tables.ax_mass)
    cubic = np.asarray(tables.cubic_norm, dtype=bool)
    assert cubic.tolist() == [m % 2 == 0 for _, m in grid.layouts["AE"].modes]
    rng = np.random.default_rng(5)
    n = 25
    mass, q = 10 ** rng.uniform(grid.log10_mass[0], grid.log10_mass[-1], n), rng.uniform(1, grid.q[-1], n)
    chi1, chi2 = rng.uniform(-0.99, 0.99, n), rng.uniform(-0.99, 0.99, n)
    prepared = grid.prepare(mass, q, chi1, chi2)
    coordinates = grid._coordinates(mass, q, chi1, chi2)
    for e in range(n):
        x = (coordinates[1][e], coordinates[2][e], coordinates[3][e], coordinates[0][e])
        log_norm = np.zeros(cubic.size)
        for flag in (True, False):
            stencils = [_lagrange(axes[k], x[k], flag or k == 3) for k in range(4)]
            for combo in itertools.product(*(zip(*s) for s in stencils)):
                index = tuple(c[0] for c in combo)
                log_norm[cubic == flag] += np.prod([c[1] for c in combo]) * tables.log_norm[index][cubic == flag]
        matrices = [np.zeros(t.shape[-1]) for t in (tables.table_ae, tables.table_t)]
        for combo in itertools.product(*(zip(*_lagrange(axes[k], x[k], k < 3)) for k in range(4))):
            index = tuple(c[0] for c in combo)
            w = np.prod([c[1] for c in combo])
            matrices[0] += w * tables.table_ae[index]
            matrices[1] += w * tables.table_t[index]
        amplitude = np.exp(0.5 * log_norm)
        for got, matrix, pairs in ((prepared.gram_ae[e], matrices[0], tables.pair_ae),
                                   (prepared.gram_t[e], matrices[1], tables.pair_t)):
            expected = matrix * amplitude[pairs[:, 0]] * amplitude[pairs[:, 1]]
            assert np.allclose(got, expected, rtol=2e-6, atol=1e-7 * np.abs(expected).max())


def test_cubic_matrices_pass_through_the_nodes_and_keep_every_snr_finite(grid):
    """The normalised matrices' cubic (docs/grid.md §6) gives the stored matrices back at a node, and
    over 200,000 draws of the whole range, the axes' ends and face-on binaries included, every SNR is
    finite and >= 0 (a form that a cubic leaves below zero, at SNR^2 of rounding size, is taken as 0)."""
    tables = grid.intrinsic_tables
    node = (3, 7, 2, 20)
    prepared = grid.prepare(10 ** grid.log10_mass[node[3]], grid.q[node[0]], grid.chi1z[node[1]], grid.chi2z[node[2]])
    amplitude = np.exp(0.5 * tables.log_norm[node])
    expected = tables.table_ae[node] * amplitude[tables.pair_ae[:, 0]] * amplitude[tables.pair_ae[:, 1]]
    assert np.allclose(prepared.gram_ae[0], expected, rtol=1e-6, atol=1e-7 * np.abs(expected).max())
    rng = np.random.default_rng(8)
    n = 200_000
    ends = lambda axis: np.where(rng.uniform(size=n) < 0.1, rng.choice([axis[0], axis[-1]], n),  # noqa: E731
                                 rng.uniform(axis[0], axis[-1], n))
    mass = 10 ** ends(grid.log10_mass)
    iota = np.where(rng.uniform(size=n) < 0.1, 0.0, np.arccos(rng.uniform(-1, 1, n)))
    tot, mem = grid.snr(mass, ends(grid.q), ends(grid.chi1z), ends(grid.chi2z), 10 ** rng.uniform(3, 5, n), iota,
                        rng.uniform(0, 2 * math.pi, n), rng.uniform(0, math.pi, n), rng.uniform(0, 2 * math.pi, n),
                        np.arcsin(rng.uniform(-1, 1, n)), rng.uniform(0, 4 * YEAR_S, n))
    assert np.all(np.isfinite(tot)) and np.all(np.isfinite(mem))
    assert np.all(tot > 0) and np.all(mem >= 0)


def _clustered_events(grid, rng, n):
    """Events of every kind stage 1 meets: uniform, clustered in a few cells (as a catalogue's are), exactly on
    nodes of each axis (rows of weight 0, so neighbours with other stencils), at the axes' ends, and outside."""
    lo, hi = grid.log10_mass[0], grid.log10_mass[-1]
    k = n // 5
    uniform = (10 ** rng.uniform(lo, hi, k), rng.uniform(1, grid.q[-1], k), rng.uniform(-0.99, 0.99, k),
               rng.uniform(-0.99, 0.99, k))
    centre = (10 ** rng.uniform(lo, hi, 6), rng.uniform(1, 9, 6), rng.uniform(-0.9, 0.9, 6), rng.uniform(-0.9, 0.9, 6))
    pick = rng.integers(0, 6, 2 * k)
    clustered = (centre[0][pick] * 10 ** rng.normal(0, 0.01, 2 * k),
                 centre[1][pick] * (1 + rng.uniform(0, 0.01, 2 * k)),
                 np.clip(centre[2][pick] + rng.normal(0, 0.005, 2 * k), -0.99, 0.99),
                 np.clip(centre[3][pick] + rng.normal(0, 0.005, 2 * k), -0.99, 0.99))
    on_nodes = [a.copy() for a in (c[:k] for c in clustered)]
    on_nodes[0][: k // 4] = 10 ** grid.log10_mass[rng.integers(0, grid.log10_mass.size, k // 4)]
    on_nodes[1][k // 4: k // 2] = grid.q[rng.integers(0, grid.q.size, k // 2 - k // 4)]
    on_nodes[2][k // 2: 3 * k // 4] = grid.chi1z[rng.integers(0, grid.chi1z.size, 3 * k // 4 - k // 2)]
    on_nodes[3][3 * k // 4:] = grid.chi2z[rng.integers(0, grid.chi2z.size, k - 3 * k // 4)]
    rest = n - 4 * k
    edges = (10 ** rng.choice([lo, hi, lo - 0.1, hi + 0.1], rest), rng.choice([1.0, grid.q[-1], 12.0], rest),
             rng.choice([-0.99, 0.99, 0.995], rest), rng.uniform(-0.99, 0.99, rest))
    parts = (uniform, clustered, tuple(on_nodes), edges)
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(4))


@pytest.mark.parametrize("threads", [1, 2])
def test_stage_one_in_cell_order_gives_the_previous_kernels_bits(grid, threads):
    """SNRGrid.prepare (events in cell order, rows eight to a pass, events of one stencil four at a time)
    against the previous stage 1 (reference.prepare_events: the caller's order, one event and one row at a
    time), bit for bit, for events of every kind in shuffled order, and the same bits in any input order."""
    rng = np.random.default_rng(31)
    events = _clustered_events(grid, rng, 6000)
    order = rng.permutation(events[0].size)
    events = tuple(a[order] for a in events)
    previous = reference.prepare(grid, *events)
    assert 0 < np.count_nonzero(previous[2]) < events[0].size // 5   # some outside the grid, not many
    try:
        set_threads(threads)
        now = grid.prepare(*events, warn=False)
        again = rng.permutation(events[0].size)
        permuted = grid.prepare(*(a[again] for a in events), warn=False)
    finally:
        set_threads(None)
    for got, want in zip((now.gram_ae, now.gram_t, now.status), previous):
        assert np.array_equal(got, want, equal_nan=True)
    assert np.isnan(now.gram_ae[now.status != 0]).all() and np.isfinite(now.gram_ae[now.status == 0]).all()
    for got, want in zip((permuted.gram_ae, permuted.gram_t, permuted.status), (now.gram_ae, now.gram_t, now.status)):
        assert np.array_equal(got, want[again], equal_nan=True)


def test_stage_one_of_no_event_and_of_one_event(grid):
    empty = grid.prepare(np.array([]), np.array([]), np.array([]), np.array([]))
    assert empty.gram_ae.shape == (0, grid.gram_ae.shape[-1]) and empty.status.size == 0
    one = grid.prepare(3e5, 2.5, 0.3, -0.4)
    previous = reference.prepare(grid, 3e5, 2.5, 0.3, -0.4)
    assert np.array_equal(one.gram_ae, previous[0]) and np.array_equal(one.gram_t, previous[1])
    with pytest.warns(Warning, match="outside the grid"):
        outside = grid.prepare(1e12, 2.5, 0.3, -0.4)
    assert outside.status.tolist() == [1] and np.isnan(outside.gram_ae).all()


def test_cell_order_is_the_stable_sort_by_cell_with_outside_events_last(grid):
    rng = np.random.default_rng(4)
    events = _clustered_events(grid, rng, 3000)
    coordinates = grid._coordinates(*events)
    tables = grid.intrinsic_tables
    order = kernels.cell_order(tables, *coordinates)
    axes = (tables.ax_q, tables.ax_c1, tables.ax_c2, tables.ax_mass)
    x = (coordinates[1], coordinates[2], coordinates[3], coordinates[0])
    cells = [np.clip(np.searchsorted(ax, v, side="right") - 1, 0, ax.size - 2) for ax, v in zip(axes, x)]
    outside = grid.locate(*events) != 0
    key = np.ravel_multi_index(cells, [ax.size - 1 for ax in axes])
    key[outside] = key.max() + 1
    assert np.array_equal(order, np.argsort(key, kind="stable"))


def test_row_sums_eight_four_and_one_at_a_time_are_the_row_by_row_sum():
    """_add_rows and _add_rows_shared (2 and 4 events) against the plain loop, for every remainder of rows."""
    rng = np.random.default_rng(9)
    table = rng.standard_normal((40, 37)).astype(np.float32)
    for n_rows in range(0, 20):
        rows = rng.integers(0, 40, 20)
        weights = rng.standard_normal((4, 20))
        want = np.zeros((4, 37))
        for e in range(4):
            for r in range(n_rows):
                want[e] = want[e] + weights[e, r] * table[rows[r]].astype(np.float64)
        got = np.zeros(37)
        kernels._add_rows(got, table, rows, weights[0], n_rows)
        assert np.array_equal(got, want[0])
        for n_events in (2, 4):
            shared = np.zeros((n_events, 37))
            kernels._add_rows_shared(shared, n_events, table, rows, weights[:n_events], n_rows)
            assert np.array_equal(shared, want[:n_events])


@pytest.mark.parametrize("threads", [1, 2])
def test_one_shot_in_cell_order_gives_the_bits_of_the_callers_order(grid, threads):
    """SNRGrid.snr (binaries taken in cell order, results put back) against the same kernel run in the
    caller's order, bit for bit, with clustered, on-node and outside binaries; and for no and one binary."""
    rng = np.random.default_rng(17)
    events = _clustered_events(grid, rng, 3000)
    n = events[0].size
    extrinsic = (10 ** rng.uniform(0, 5, n), np.arccos(rng.uniform(-1, 1, n)), rng.uniform(0, 2 * math.pi, n),
                 rng.uniform(0, math.pi, n), rng.uniform(0, 2 * math.pi, n), np.arcsin(rng.uniform(-1, 1, n)),
                 rng.uniform(0, 10 * YEAR_S, n))
    try:
        set_threads(threads)
        with pytest.warns(Warning, match="outside the grid"):
            tot, mem = grid.snr(*events, *extrinsic)
    finally:
        set_threads(None)
    from memforecast.grid.interp import _DRAW_BOUNDS
    from memforecast.physics.response import equatorial_to_ecliptic

    coordinates = grid._coordinates(*events)
    lon, lat = equatorial_to_ecliptic(extrinsic[4], extrinsic[5])
    status, in_turn_tot, in_turn_mem = np.empty(n, dtype=np.int8), np.empty(n), np.empty(n)
    kernels.snr_events(grid.intrinsic_tables, grid.extrinsic_tables, *coordinates, *extrinsic[:4],
                       np.ascontiguousarray(lon), np.ascontiguousarray(lat), extrinsic[6], _DRAW_BOUNDS, status,
                       in_turn_tot, in_turn_mem, 0, n)
    assert 0 < np.isnan(tot).sum() < n // 5
    assert np.array_equal(tot, in_turn_tot, equal_nan=True) and np.array_equal(mem, in_turn_mem, equal_nan=True)
    empty = grid.snr(*([np.array([])] * 11))
    assert empty[0].shape == (0,)
    single = grid.snr(*(a[:1] for a in events), *(a[:1] for a in extrinsic))
    assert np.array_equal(single[0], tot[:1], equal_nan=True) and np.array_equal(single[1], mem[:1], equal_nan=True)


_FRESH = """
import numpy as np, sys
sys.path.insert(0, {tests!r})
from test_lookup_kernels import _clustered_events
from memforecast.grid import load_grid
grid = load_grid()
events = _clustered_events(grid, np.random.default_rng(31), 2000)
prepared = grid.prepare(*events, warn=False)
np.savez({out!r}, ae=prepared.gram_ae, t=prepared.gram_t)
"""


@pytest.mark.slow  # compiles stage 1 afresh in a subprocess (~30 s)
def test_stage_one_compiled_afresh_gives_the_cached_bits(grid, tmp_path):
    """Stage 1 compiled into an empty numba cache gives the bits of the cached kernels of this process:
    its sums are written without fastmath, so no compilation can fuse a multiply and an add."""
    import os
    import subprocess
    import sys

    out = tmp_path / "fresh.npz"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    code = _FRESH.format(tests=os.path.dirname(__file__), out=str(out))
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=600)
    fresh = np.load(out)
    cached = grid.prepare(*_clustered_events(grid, np.random.default_rng(31), 2000), warn=False)
    assert np.array_equal(fresh["ae"], cached.gram_ae, equal_nan=True)
    assert np.array_equal(fresh["t"], cached.gram_t, equal_nan=True)
