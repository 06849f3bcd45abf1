"""SNR grids: representation accuracy, exact scalings, file integrity, builds that resume and agree."""

import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import needs, require

from memforecast.errors import InputError
from memforecast.grid import layout, schema
from memforecast.grid.build import GridConfig, build_grid, compute_node
from memforecast.grid.interp import GridRangeWarning, load_grid_file as load_grid
from memforecast.runtime.provenance import grid_rtol, platform_fingerprint
from memforecast.physics.snr import compute_snr

SMALL = dict(log10_mass={"start": 4.0, "stop": 8.0, "num": 5}, q=[1.5, 3.0], chi1z=[0.0, 0.5], chi2z=[-0.3, 0.3],
             nodes_per_chunk=1, sky={"n_sky": 1200, "n_f": 500, "n_lon": 96, "n_lat": 49, "n_rotation": 1024})


def write_toml(path, config):
    lines = []
    tables = {}
    for key, value in config.items():
        if isinstance(value, dict):
            tables[key] = value
        else:
            lines.append(f"{key} = {json.dumps(value)}")
    for key, value in tables.items():
        lines.append(f"[{key}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in value.items()]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def small_grid(tmp_path_factory):
    """A small grid built here from real waveforms: the tests that use it need the build packages."""
    require("pyseobnr", "lisaorbits")
    out = tmp_path_factory.mktemp("grid") / "small.parquet"
    meta = build_grid(GridConfig(**SMALL), str(out), workers=2)
    return str(out), meta


def test_pack_round_trip():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(7, 7)) + 1j * rng.normal(size=(7, 7))
    h = a + a.conj().T
    assert np.allclose(layout.unpack_hermitian(layout.pack_hermitian(h), 7), h)
    lay = layout.make_layout([(2, 2), (3, 3)], 6, 5, 3)
    assert layout.make_layout([(2, 2), (2, 1), (3, 3)], 6, 5, 3, {"21": 2}).ranks == (6, 2, 3, 5)
    assert lay.size == 14 and lay.packed_size == 14 * 15
    assert list(lay.slot_mode[:6]) == [0] * 6 and lay.memory_slots == slice(9, 14)


def test_grid_reproduces_direct_snr_at_nodes(small_grid, rng):
    """At grid nodes only the sky factorisation and the spectra's positive-frequency form are approximate."""
    path, _ = small_grid
    grid = load_grid(path)
    errors_tot, errors_mem = [], []
    for _ in range(24):
        mass = 10 ** rng.choice([5.0, 6.0, 7.0])
        q, c1, c2 = rng.choice([1.5, 3.0]), rng.choice([0.0, 0.5]), rng.choice([-0.3, 0.3])
        iota, phi, psi = math.acos(rng.uniform(-1, 1)), rng.uniform(0, 2 * math.pi), rng.uniform(0, math.pi)
        ra, dec, tc = rng.uniform(0, 2 * math.pi), math.asin(rng.uniform(-1, 1)), rng.uniform(0, 1.3e8)
        direct = compute_snr(mass, q, c1, c2, 3e3, iota, phi, psi, ra=ra, dec=dec, t_c=tc)
        tot, mem = grid.snr(mass, q, c1, c2, 3e3, iota, phi, psi, ra, dec, tc)
        errors_tot.append(float(tot) / direct.snr_tot - 1)
        errors_mem.append(float(mem) / direct.snr_mem - 1)
    assert np.median(np.abs(errors_tot)) < 0.005 and np.max(np.abs(errors_tot)) < 0.03
    assert np.median(np.abs(errors_mem)) < 0.005 and np.max(np.abs(errors_mem)) < 0.03


def test_exact_scalings(small_grid):
    grid = load_grid(small_grid[0])
    args = (2e6, 2.0, 0.2, 0.1)
    prepared = grid.prepare(*args)
    tot1, mem1 = grid.evaluate(prepared, [0, 0], [1e3, 1e4], 1.0, 0.3, 0.2, 1.0, 0.4, 1e6)
    assert tot1[0] == pytest.approx(10 * tot1[1], rel=1e-12) and mem1[0] == pytest.approx(10 * mem1[1], rel=1e-12)
    iotas = np.array([0.0, 0.4, 1.0, math.pi / 2, 2.5])
    tot, mem = grid.evaluate(prepared, np.zeros(5, int), 1e4, iotas, 0.3, 0.2, 1.0, 0.4, 1e6)
    assert mem[0] == 0.0
    assert np.allclose(mem[1:], mem[3] * np.sin(iotas[1:]) ** 2, rtol=1e-3)  # harmonic table interpolation
    # the memory does not depend on phi_ref (m = 0)
    _, mem_phi = grid.evaluate(prepared, np.zeros(4, int), 1e4, 1.0, [0.0, 1.0, 2.0, 5.0], 0.2, 1.0, 0.4, 1e6)
    assert np.allclose(mem_phi, mem_phi[0], rtol=1e-12)


def test_two_stage_equals_one_shot(small_grid):
    grid = load_grid(small_grid[0])
    tot, mem = grid.snr(3e6, 2.2, 0.1, 0.0, 5e3, 1.2, 0.4, 0.9, 2.0, -0.4, 5e7)
    from memforecast.physics.response import equatorial_to_ecliptic

    lon, lat = equatorial_to_ecliptic(2.0, -0.4)
    prepared = grid.prepare(3e6, 2.2, 0.1, 0.0)
    tot2, mem2 = grid.evaluate(prepared, [0], 5e3, 1.2, 0.4, 0.9, float(lon), float(lat), 5e7)
    assert float(tot) == tot2[0] and float(mem) == mem2[0]


def test_outside_points_are_nan_and_counted(small_grid):
    grid = load_grid(small_grid[0])
    with pytest.warns(GridRangeWarning, match=r"3 of 5 points lie outside the grid.*mass: 1.*q: 1.*chi1z: 1"):
        prepared = grid.prepare([1e6, 1e9, 1e6, 1e6, 1e6], [2.0, 2.0, 4.0, 2.0, 2.0], [0.1, 0.1, 0.1, 0.9, 0.1],
                                [0.0, 0.0, 0.0, 0.0, 0.2])
    tot, mem = grid.evaluate(prepared, np.arange(5), 1e4, 1.0, 0.0, 0.0, 1.0, 0.2, 0.0)
    assert np.isfinite(tot[[0, 4]]).all() and np.isnan(tot[1:4]).all() and np.isnan(mem[1:4]).all()
    assert prepared.outside_by_axis() == {"mass": 1, "q": 1, "chi1z": 1}


def test_truncated_or_edited_grid_is_refused(small_grid, tmp_path):
    path, meta = small_grid
    data = open(path, "rb").read()
    truncated = tmp_path / "truncated.parquet"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(schema.GridFileError, match="truncated or corrupt"):
        load_grid(str(truncated))
    columns, aux, stored = schema.read_grid(path)
    columns["gram_ae"] = columns["gram_ae"].copy()
    columns["gram_ae"][3, 5] *= 1.001
    import pyarrow.parquet as pq

    table = schema.to_arrow(columns).replace_schema_metadata(pq.read_schema(path).metadata)
    edited = tmp_path / "edited.parquet"
    pq.write_table(table, edited)
    with pytest.raises(schema.GridFileError, match="fails its data checksum"):
        load_grid(str(edited))
    stored = dict(stored, format_version=99)
    newer = tmp_path / "newer.parquet"
    pq.write_table(schema.to_arrow(columns).replace_schema_metadata(
        {schema.META_KEY: json.dumps(stored).encode(), schema.AUX_KEY: pq.read_schema(path).metadata[schema.AUX_KEY]}),
        newer)
    with pytest.raises(schema.GridFileError, match="format version 99"):
        load_grid(str(newer))


def test_lookups_need_no_waveform_or_orbit_package(small_grid):
    code = (
        "import sys; from memforecast.grid import load_grid; g = load_grid(sys.argv[1]); "
        "print(float(g.snr(1e6, 2.0, 0.1, 0.0, 1e4, 1.0, 0.0, 0.0, 1.0, 0.2)[0])); "
        "bad = [m for m in ('pyseobnr', 'lal', 'lalsimulation', 'gwsurrogate', 'lisaorbits', 'lisagwresponse', 'pytdi') "
        "if m in sys.modules]; assert not bad, bad"
    )
    out = subprocess.run([sys.executable, "-c", code, small_grid[0]], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout.strip()) > 0


def test_killed_build_resumes_to_the_same_grid(small_grid, tmp_path):
    config = tmp_path / "small.toml"
    write_toml(config, SMALL)
    out = tmp_path / "resumed.parquet"
    cmd = [sys.executable, "-m", "memforecast.cli", "build-grid", "--config", str(config), "--out", str(out),
           "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    parts = tmp_path / "resumed.parquet.parts"
    deadline = time.time() + 240
    while time.time() < deadline:
        if parts.is_dir() and len([p for p in os.listdir(parts) if p.endswith(".parquet")]) >= 1:
            break
        time.sleep(0.2)
    os.killpg(proc.pid, 9)  # the whole build, workers included, as a killed job would be
    proc.wait()
    finished = len([p for p in os.listdir(parts) if p.endswith(".parquet")])
    assert 1 <= finished < 8 and not out.exists()
    refused = subprocess.run(cmd, capture_output=True, text=True)
    assert refused.returncode != 0 and "--resume" in refused.stderr
    assert subprocess.run(cmd + ["--resume"], capture_output=True).returncode == 0
    assert schema.read_grid(str(out))[2]["data_checksum"] == small_grid[1]["data_checksum"]
    assert open(out, "rb").read() == open(small_grid[0], "rb").read()


def test_grid_metadata_records_the_cpu_and_library_versions(small_grid):
    """A new grid names the instruction set and versions that computed it (docs/reproducibility.md §1)."""
    platforms = schema.read_grid(small_grid[0])[2]["platforms"]
    assert platforms == [platform_fingerprint()]   # built here, chunks in local processes
    assert platforms[0]["numpy_simd"] in platforms[0]["numpy_simd_enabled"] + platforms[0]["numpy_simd_baseline"]


def test_dask_build_is_identical(small_grid, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        meta = build_grid(GridConfig(**SMALL), str(tmp_path / "dask.parquet"), scheduler=cluster.scheduler_address)
    assert meta["data_checksum"] == small_grid[1]["data_checksum"]
    a = schema.read_grid(str(tmp_path / "dask.parquet"))[0]
    b = schema.read_grid(small_grid[0])[0]
    for name in schema.DATA_COLUMNS:
        assert np.array_equal(a[name], b[name]), name


SHIPPED = os.path.join(os.path.dirname(__file__), "..", "grids", "default.parquet")


@pytest.mark.stored_values
@pytest.mark.skipif(not os.path.isfile(SHIPPED), reason="no shipped grid in this checkout")
@needs("pyseobnr", "lisaorbits")
def test_shipped_grid_matches_a_rebuilt_slice():
    """Rebuild two nodes of the shipped grid with its own recorded configuration and compare.

    Within the cross-CPU contract (docs/reproducibility.md §2): another instruction set rebuilds
    the grid to another checksum, with data within ~2e-7 relative of the shipped file's."""
    from memforecast.grid.sky import build_factorization

    columns, aux, meta = schema.read_grid(SHIPPED)
    config = GridConfig.from_dict(meta["build"]["config"])
    assert config.to_dict() == GridConfig.from_toml(os.path.join(os.path.dirname(SHIPPED), "default.toml")).to_dict()
    layouts = config.layouts()
    factorization = build_factorization({g: max(layouts[g].ranks) for g in layouts}, **config.sky,
                                        f_min_hz=config.f_min_hz, f_max_hz=config.f_max_hz)
    assert np.allclose(factorization.table["AE"][..., :6].real, aux["sky_AE_re"], rtol=0, atol=1e-6)
    _, q_axis, c1_axis, c2_axis = config.axes()
    for node in ((2, 1, 5), (6, 4, 0)):
        rows, _ = compute_node(config, factorization.basis, *node)
        match = (columns["q"] == q_axis[node[0]]) & (columns["chi1z"] == c1_axis[node[1]]) & \
                (columns["chi2z"] == c2_axis[node[2]])
        assert match.sum() == rows["log_norm"].shape[0]
        assert np.allclose(columns["log_norm"][match], rows["log_norm"], rtol=0, atol=1e-9)
        rtol = grid_rtol(config.gram_mantissa_bits)
        assert np.allclose(columns["gram_ae"][match], rows["gram_ae"], rtol=rtol, atol=1e-6)
        assert np.allclose(columns["gram_t"][match], rows["gram_t"], rtol=rtol, atol=1e-6)
        assert np.allclose(aux["segment_bounds_m"][node], rows["segment_m"], rtol=1e-9)


def test_one_shot_pass_gives_the_two_stage_bits_and_counts_outside(small_grid, monkeypatch):
    """SNRGrid.snr (both stages in one kernel pass, 32 events side by side) gives, bit for bit, the
    two stages run block by block (reference.snr_blocks, any block size), on any number of threads,
    and counts the events outside the grid."""
    from memforecast.grid import reference, set_threads

    grid = load_grid(small_grid[0])
    rng = np.random.default_rng(4)
    n = 150
    args = (10 ** rng.uniform(4.2, 8.2, n), rng.uniform(1.5, 3.0, n), rng.uniform(0.0, 0.5, n),
            rng.uniform(-0.3, 0.3, n), 1e4, rng.uniform(0, 3, n), 0.3, 0.2, rng.uniform(0, 6, n), 0.1, 0.0)
    results = []
    try:
        for threads in (1, 2):
            set_threads(threads)
            with pytest.warns(GridRangeWarning) as caught:
                results.append(grid.snr(*args))
    finally:
        set_threads(None)
    monkeypatch.setattr(reference, "SNR_BLOCK", 7)
    results.append(reference.snr_blocks(grid, *args))
    tot, mem = results[0]
    assert 0 < np.isnan(tot).sum() < n
    for other in results[1:]:
        assert np.array_equal(tot, other[0], equal_nan=True) and np.array_equal(mem, other[1], equal_nan=True)
    assert np.isnan(tot).sum() == int(str(caught[0].message).split(" of")[0])


def test_arrays_of_different_lengths_are_named(small_grid):
    grid = load_grid(small_grid[0])
    with pytest.raises(InputError, match=r"SNRGrid.snr: .*mass_msun, q: length 3; distance_mpc: length 2"):
        grid.snr([1e6, 2e6, 3e6], [2.0, 2.0, 2.0], 0.1, 0.0, [1e4, 2e4], 1.0, 0.0, 0.0, 1.0, 0.2)
    prepared = grid.prepare([1e6, 2e6], 2.0, 0.1, 0.0)
    with pytest.raises(InputError, match=r"SNRGrid.evaluate: .*event: length 3; inclination: length 2"):
        grid.evaluate(prepared, [0, 1, 1], 1e4, [1.0, 2.0], 0.0, 0.0, 1.0, 0.2)


@pytest.mark.slow
def test_build_does_not_depend_on_blas_threads(tmp_path):
    """The configuration that once gave two checksums: a pool run with BLAS on 1 and on 2 threads."""
    config = dict(SMALL, log10_mass={"start": 4.0, "stop": 8.0, "num": 5}, q=[1.0, 2.0, 4.0], chi1z=[0.0, 0.5],
                  chi2z=[-0.3, 0.3])
    write_toml(tmp_path / "small.toml", config)
    checksums = []
    for threads in ("1", "2"):
        env = dict(os.environ, OMP_NUM_THREADS=threads, OPENBLAS_NUM_THREADS=threads, MKL_NUM_THREADS=threads)
        out = tmp_path / f"blas{threads}.parquet"
        subprocess.run([sys.executable, "-m", "memforecast", "build-grid", "--config", str(tmp_path / "small.toml"),
                        "--out", str(out), "--workers", "2"], check=True, env=env, capture_output=True)
        checksums.append(schema.read_grid(str(out))[2]["data_checksum"])
    assert checksums[0] == checksums[1]


def test_segment_bounds_are_the_nodes_segments_scaled_by_mass(small_grid):
    """The grid stores each node's analysed segment [t_start, t_end] (in M, about the (2,2) peak):
    at a node it is the direct waveform's first and last sample times M; it scales linearly with
    the detector-frame mass; between nodes it lies between the nodes' values; outside, NaN."""
    from memforecast.constants import MSUN_S
    from memforecast.physics.waveforms import generate_modes

    grid = load_grid(small_grid[0])
    times, _ = generate_modes("SEOBNRv5HM", 3.0, 0.5, -0.3)
    start, end = grid.segment_bounds_s(np.array([1e5, 1e7]), 3.0, 0.5, -0.3)
    assert np.allclose(start, times[0] * np.array([1e5, 1e7]) * MSUN_S, rtol=1e-12)
    assert np.allclose(end, times[-1] * np.array([1e5, 1e7]) * MSUN_S, rtol=1e-12)
    assert start[0] < 0 < end[0] and -start[0] > 10 * 2 * np.pi / 0.2 * 1e5 * MSUN_S  # ten cycles at M omega < 0.1
    corners = [grid.segment_bounds_s(1e6, q, c1, -0.3)[0] for q in (1.5, 3.0) for c1 in (0.0, 0.5)]
    middle = grid.segment_bounds_s(1e6, 2.0, 0.25, -0.3)[0]
    assert min(corners) <= middle <= max(corners)
    assert np.isnan(grid.segment_bounds_s(1e6, 5.0, 0.0, 0.0)[0])


def test_default_configuration_is_the_shipped_grids():
    """GridConfig's defaults (which the registry's named grids start from) spell the shipped grid's
    configuration, grids/default.toml, and the file's own recorded configuration: a named grid and the
    default differ only by their overrides."""
    meta = schema.read_grid(SHIPPED)[2]
    toml = GridConfig.from_toml(os.path.join(os.path.dirname(SHIPPED), "default.toml")).to_dict()
    assert GridConfig().to_dict() == toml == meta["build"]["config"]


def test_a_galactic_grid_builds_and_matches_the_direct_snr(tmp_path):
    """The Galactic grids build (the A/E group takes A's PSD: the foreground's A and E projections differ
    only by the numerical sky average) and reproduce the direct SNR with the foreground at a node."""
    require("pyseobnr", "lisaorbits")
    from memforecast.physics.snr import compute_snr

    small = dict(SMALL, log10_mass={"start": 5.5, "stop": 6.5, "num": 3}, galactic=True, observation_years=4.0)
    out = tmp_path / "galactic.parquet"
    build_grid(GridConfig(**small), str(out), workers=1)
    grid = load_grid(str(out))
    assert grid.meta["noise"]["galactic"] and grid.meta["noise"]["galactic_convention"] == "tn-6link"
    tot, mem = grid.snr(10 ** 6.0, 3.0, 0.5, -0.3, 1e4, 1.0, 0.3, 0.2, 1.0, 0.3, 0.0)
    direct = compute_snr(10 ** 6.0, 3.0, 0.5, -0.3, 1e4, 1.0, 0.3, 0.2, ra=1.0, dec=0.3, galactic=True)
    without = compute_snr(10 ** 6.0, 3.0, 0.5, -0.3, 1e4, 1.0, 0.3, 0.2, ra=1.0, dec=0.3)
    assert mem == pytest.approx(direct.snr_mem, rel=0.01) and direct.snr_mem < 0.95 * without.snr_mem
    assert tot == pytest.approx(direct.snr_tot, rel=0.02)


def test_odd_modes_are_normalised_by_the_22_power(small_grid):
    """Odd-m entries are stored over the (2,2) power (their own vanishes at q = 1, equal spins); the file says so,
    and a file without the record is read with every mode over its own power (the layout before 2026-12-17)."""
    from memforecast.grid.interp import normalising_modes_of

    modes = ((2, 2), (2, 1), (3, 3), (3, 2), (4, 4), (4, 3), (2, 0))
    assert list(layout.normalising_modes(modes)) == [0, 0, 0, 3, 4, 0, 6]
    assert list(normalising_modes_of({}, modes)) == list(range(7))
    grid = load_grid(small_grid[0])
    assert grid.meta["normalised_by"] == list(layout.normalising_modes(grid.layouts["AE"].modes))
    # an odd mode's first diagonal entry over the (2,2) power is its power ratio, not 1
    lay = grid.layouts["AE"]
    j21 = lay.modes.index((2, 1))
    s21 = int(np.nonzero((lay.slot_mode == j21) & (lay.slot_rank == 0))[0][0])
    diagonal = grid.gram_ae[..., layout.packed_index(s21, s21, lay.size)]
    ratio = np.exp(grid.log_norm[..., j21] - grid.log_norm[..., 0])
    stored_bits = grid.meta["build"]["config"]["gram_mantissa_bits"]  # the tables' rounding (docs/grid.md §8)
    assert np.allclose(diagonal, ratio, rtol=grid_rtol(stored_bits), atol=1e-9)


def test_rounded_mantissas_move_each_value_by_at_most_half_a_step():
    """schema.round_mantissa: round to nearest on the magnitude, the exponent's full range kept
    (values of 1e-30 survive, as float16 would not), idempotent, the dropped bits zero, and 23 bits
    (a whole float32 mantissa) the identity."""
    rng = np.random.default_rng(3)
    values = (rng.normal(size=20000) * 10.0 ** rng.uniform(-30, 3, 20000)).astype(np.float32)
    assert np.array_equal(schema.round_mantissa(values, 23), values)
    for bits in (15, 11, 7):
        rounded = schema.round_mantissa(values, bits)
        assert rounded.dtype == np.float32 and np.all(np.sign(rounded) == np.sign(values))
        relative = np.abs(rounded.astype(float) / values.astype(float) - 1.0)
        assert relative.max() <= 2.0 ** -(bits + 1) * (1 + 1e-6)
        assert relative.max() > 0.5 * 2.0 ** -(bits + 1)  # it does round
        assert np.all(rounded.view(np.uint32) & np.uint32((1 << (23 - bits)) - 1) == 0)
        assert np.array_equal(schema.round_mantissa(rounded, bits), rounded)
    special = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0], dtype=np.float32)
    assert np.array_equal(schema.round_mantissa(special, 11).view(np.uint32), special.view(np.uint32))
    for bits in (0, 24):
        with pytest.raises(InputError, match=f"`gram_mantissa_bits={bits}`"):
            schema.round_mantissa(values, bits)
    with pytest.raises(InputError, match="`gram_mantissa_bits=30`"):
        GridConfig(gram_mantissa_bits=30)
    assert "gram_mantissa_bits" not in GridConfig(**{**SMALL, "gram_mantissa_bits": 23}).to_dict()
    assert GridConfig(**{**SMALL, "gram_mantissa_bits": 12}).to_dict()["gram_mantissa_bits"] == 12


@needs("pyseobnr", "lisaorbits")
def test_a_node_stored_with_fewer_mantissa_bits_changes_its_snrs_by_less_than_their_step():
    """compute_node with gram_mantissa_bits = 11 against full float32: every stored entry within
    half a step (2**-12) of the unrounded one, and so the node's SNR^2 forms, at random sky
    coefficients, within 2**-12 of the form of the entries' magnitudes (docs/grid.md §8; over
    200,000 whole-range draws of the shipped grid the SNRs moved by at most 1.6e-4)."""
    from memforecast.grid.sky import build_factorization

    config = GridConfig(**{**SMALL, "gram_mantissa_bits": 23})
    rounded_config = GridConfig(**{**SMALL, "gram_mantissa_bits": 11})
    layouts = config.layouts()
    basis = build_factorization({g: max(layouts[g].ranks) for g in layouts}, **config.sky).basis
    full, _ = compute_node(config, basis, 1, 0, 1)
    rounded, _ = compute_node(rounded_config, basis, 1, 0, 1)
    assert np.array_equal(full["log_norm"], rounded["log_norm"])
    rng = np.random.default_rng(2)
    for name, group in (("gram_ae", "AE"), ("gram_t", "T")):
        a, b = full[name].astype(float), rounded[name].astype(float)
        assert not np.array_equal(a, b)
        assert np.all(np.abs(b - a) <= 2.0 ** -12 * np.abs(a) * (1 + 1e-6))
        size = layouts[group].size
        gamma = rng.normal(size=(50, size)) + 1j * rng.normal(size=(50, size))
        for k in range(a.shape[0]):
            qa, qb = (layout.unpack_hermitian(x[k], size) for x in (a, b))
            form_a = np.einsum("ni,ij,nj->n", gamma.conj(), qa, gamma).real
            form_b = np.einsum("ni,ij,nj->n", gamma.conj(), qb, gamma).real
            bound = np.einsum("ni,ij,nj->n", np.abs(gamma), np.abs(qa), np.abs(gamma))
            assert np.all(np.abs(form_b - form_a) <= 2.0 ** -12 * bound * (1 + 1e-6))
