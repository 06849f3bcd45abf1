"""Universes: distinct files per universe, isotropic extrinsic draws, grid-range drops, grouped layout."""

import math

import numpy as np
import pytest
from scipy import stats as sps

from memforecast.population.catalogs.readers import Catalogue, PopulationModel
from memforecast.constants import YEAR_S
from memforecast.grid import load_grid
from memforecast.population import universes
from memforecast.population.universes import (UNIVERSE_BATCH, draw_extrinsic, draw_extrinsic_slice,
                                              draw_file_sets, grouped_draws, prepare_population, simulate)


def hand_model(n_files=6, events_per_file=4, name="hand", outside_every=None):
    """Small catalogue: every file the same kind of loud heavy binaries at z = 1..3 (with ``outside_every=k``,
    every k-th event of a file at q = 40, outside every grid)."""
    rng = np.random.default_rng(7)
    years = []
    for f in range(n_files):
        n = events_per_file
        m2 = 10 ** rng.uniform(5, 6, n)
        q = rng.uniform(1, 4, n)
        if outside_every:
            q = np.where(np.arange(n) % outside_every == 0, 40.0, q)
        years.append(Catalogue(path=f"{f}", z=rng.uniform(1, 3, n), m1=q * m2, m2=m2,
                               chi1z=rng.uniform(-0.5, 0.5, n), chi2z=rng.uniform(-0.5, 0.5, n), n_read=n))
    return PopulationModel(name=name, directory="", years=years)


@pytest.fixture(scope="module")
def grid():
    return load_grid()


def test_file_sets_are_distinct_with_the_right_number_of_years():
    rng = np.random.default_rng(0)
    sets = draw_file_sets(rng, 20, 10, 4000)
    assert sets.shape == (4000, 10)
    assert all(len(set(row)) == 10 for row in sets)
    assert sets.min() >= 0 and sets.max() < 20
    # every file equally likely: chi-square over the 20 files
    counts = np.bincount(sets.ravel(), minlength=20)
    assert sps.chisquare(counts).pvalue > 0.01
    # and every position (the order of draws carries no preference)
    assert sps.chisquare(np.bincount(sets[:, 0], minlength=20)).pvalue > 0.01


def test_too_few_files_is_refused():
    with pytest.raises(ValueError, match="needs 10 distinct 1-year files; the model has only 4"):
        draw_file_sets(np.random.default_rng(0), 4, 10, 5)


def test_extrinsic_draws_are_isotropic_and_uniform():
    rng = np.random.default_rng(11)
    n = 200_000
    d = draw_extrinsic(rng, n, 4)
    lon, lat = d["ecliptic_longitude"], d["ecliptic_latitude"]
    n_hat = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    # isotropic: no dipole and an isotropic quadrupole <n_i n_j> = delta_ij / 3, within Monte Carlo errors
    assert np.all(np.abs(n_hat.mean(axis=1)) < 5 / math.sqrt(3 * n))
    np.testing.assert_allclose(n_hat @ n_hat.T / n, np.eye(3) / 3, atol=5 * math.sqrt(4 / 45 / n))
    assert sps.kstest(np.sin(lat), sps.uniform(-1, 2).cdf).pvalue > 0.01
    assert sps.kstest(lon, sps.uniform(0, 2 * math.pi).cdf).pvalue > 0.01
    assert sps.kstest(np.cos(d["inclination"]), sps.uniform(-1, 2).cdf).pvalue > 0.01
    assert sps.kstest(d["psi"], sps.uniform(0, math.pi).cdf).pvalue > 0.01
    assert sps.kstest(d["phase"], sps.uniform(0, 2 * math.pi).cdf).pvalue > 0.01
    assert sps.kstest(d["t_c"], sps.uniform(0, 4 * YEAR_S).cdf).pvalue > 0.01


def test_grouped_draws_give_each_universe_exactly_its_files_events():
    files = np.array([[0, 2], [1, 2], [3, 0]])
    events_by_file = [np.array([0, 1]), np.array([2]), np.array([3, 4, 5]), np.array([], dtype=int)]
    universe, event = grouped_draws(files, events_by_file)
    for u, row in enumerate(files):
        expected = sorted(np.concatenate([events_by_file[f] for f in row]))
        assert sorted(event[universe == u]) == expected
    assert np.all(np.diff(event) >= 0)  # grouped by event


def test_events_outside_the_grid_are_dropped_and_counted(grid):
    model = hand_model(2, 3)
    cat = model.years[0]
    cat.m1[0], cat.m2[0] = 12e5, 1e5            # q = 12 > 10
    cat.m1[1], cat.m2[1], cat.z[1] = 2e3, 1e3, 1.0  # M_det = 6e3 Msun < 1e4
    cat.chi1z[2] = 0.995                       # |chi| > 0.99
    pop = prepare_population(model, grid)
    assert pop.outside == {"q": 1, "mass": 1, "chi1z": 1}
    assert pop.n_events == 6 and pop.mass_msun.size == 3
    assert pop.drop_summary() == {"outside_grid_q": 1, "outside_grid_mass": 1, "outside_grid_chi1z": 1}
    assert pop.dropped_fraction == pytest.approx(0.5)
    # the detector-frame mass and luminosity distance of the kept events
    kept = model.years[1]
    np.testing.assert_allclose(pop.mass_msun, (kept.m1 + kept.m2) * (1 + kept.z))
    from memforecast.physics.params import distance_from_redshift
    np.testing.assert_allclose(pop.distance_mpc, distance_from_redshift(kept.z), rtol=1e-7)


@pytest.mark.stored_values
def test_universe_snrs_follow_isotropic_ICRS_lookups(grid):
    """One event repeated over universes: its SNR distribution matches one-shot lookups with an
    isotropic sky drawn independently in ICRS coordinates (another code path and frame)."""
    one = Catalogue(path="0", z=np.array([2.0]), m1=np.array([6e5]), m2=np.array([4e5]), chi1z=np.array([0.3]),
                    chi2z=np.array([0.1]), n_read=1)
    model = PopulationModel(name="one", directory="", years=[one])
    pop = prepare_population(model, grid)
    n = 4000
    tot = np.concatenate([b.snr_tot for b in simulate(pop, grid, 1, n, seed=3)])
    assert tot.size == n
    rng = np.random.default_rng(5)
    ra, dec = rng.uniform(0, 2 * math.pi, n), np.arcsin(rng.uniform(-1, 1, n))
    ref_tot, _ = grid.snr(pop.mass_msun[0], pop.q[0], 0.3, 0.1, pop.distance_mpc[0], np.arccos(rng.uniform(-1, 1, n)),
                          rng.uniform(0, 2 * math.pi, n), rng.uniform(0, math.pi, n), ra, dec,
                          rng.uniform(0, YEAR_S, n))
    assert sps.ks_2samp(tot, ref_tot).pvalue > 0.01
    assert np.median(tot) == pytest.approx(np.median(ref_tot), rel=0.05)


@pytest.mark.stored_values
def test_simulation_is_deterministic_and_batched(grid):
    pop = prepare_population(hand_model(), grid)
    a = list(simulate(pop, grid, 3, 2 * UNIVERSE_BATCH + 7, seed=1))
    b = list(simulate(pop, grid, 3, 2 * UNIVERSE_BATCH + 7, seed=1))
    c = list(simulate(pop, grid, 3, 2 * UNIVERSE_BATCH + 7, seed=2))
    assert [x.n_universes for x in a] == [UNIVERSE_BATCH, UNIVERSE_BATCH, 7]
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.snr_tot, y.snr_tot)
        np.testing.assert_array_equal(x.files, y.files)
    assert not np.array_equal(a[0].snr_tot, c[0].snr_tot)
    # each universe has 3 files x 4 events
    assert all(np.all(np.bincount(x.universe, minlength=x.n_universes) == 12) for x in a)


def test_extrinsic_slices_are_the_full_draws_cut():
    seed = np.random.SeedSequence(4)
    full = draw_extrinsic(np.random.default_rng(seed), 1000, 4)
    for start, stop in [(0, 1000), (0, 1), (137, 512), (999, 1000)]:
        part = draw_extrinsic_slice(seed, 1000, start, stop, 4)
        for key, values in full.items():
            np.testing.assert_array_equal(part[key], values[start:stop])


@pytest.mark.stored_values
@pytest.mark.parametrize("draw_budget, chunk", [(10 ** 9, 50_000), (500, 50_000), (10 ** 9, 2)])
def test_file_by_file_preparation_gives_the_same_batches(grid, monkeypatch, draw_budget, chunk):
    """A model above the prepared-data budget, evaluated file by file (in groups of batches when
    the draw budget is small, in chunks of a file's events when the chunk is small), gives the
    whole-model path's SNRs bit for bit."""
    model = hand_model(n_files=9, events_per_file=5)
    whole = prepare_population(model, grid)
    streamed = prepare_population(model, grid, prepared_budget=0)
    assert whole.prepared is not None and streamed.prepared is None
    monkeypatch.setattr(universes, "DRAW_BUDGET", draw_budget)
    monkeypatch.setattr(universes, "PREPARE_CHUNK", chunk)
    n = 2 * UNIVERSE_BATCH + 7
    timings = {}
    a = list(simulate(whole, grid, 3, n, seed=5, file_major=False))
    b = list(simulate(streamed, grid, 3, n, seed=5, timings=timings))
    c = list(simulate(whole, grid, 3, n, seed=5))
    assert timings["prepare"] > 0
    assert [x.n_universes for x in a] == [UNIVERSE_BATCH, UNIVERSE_BATCH, 7]  # the loops below compare batches
    for other in (b, c):
        assert [x.first for x in a] == [x.first for x in other]
        for x, y in zip(a, other):
            for key in ("files", "universe", "event", "snr_tot", "snr_mem", "snr_osc"):
                np.testing.assert_array_equal(getattr(x, key), getattr(y, key))
            assert x.stats_seed.spawn_key == y.stats_seed.spawn_key


def test_distance_table_matches_a_precise_integral_and_astropy():
    """The tabulated d_L(z) against an independent tight quadrature of astropy's own 1/E(z)
    (spline error), and against astropy's luminosity_distance (its quad tolerance)."""
    from scipy.integrate import quad
    from astropy.cosmology import Planck15
    from memforecast.physics.params import distance_from_redshift, distance_from_redshift_table

    rng = np.random.default_rng(2)
    z = np.concatenate([10 ** rng.uniform(-4, 2, 40), [0.0, 1e-6, 99.9, 150.0]])
    hubble_distance = Planck15.hubble_distance.to_value("Mpc")
    precise = np.array([(1 + zi) * hubble_distance * quad(Planck15.inv_efunc, 0, zi, epsabs=0, epsrel=1e-13)[0]
                        for zi in z])
    table = distance_from_redshift_table(z)
    positive = z > 0
    np.testing.assert_allclose(table[positive], precise[positive], rtol=1e-9)
    assert np.all(table[~positive] == 0.0)
    np.testing.assert_allclose(table, distance_from_redshift(z), rtol=1e-7)
    assert distance_from_redshift_table(z.reshape(4, 11)).shape == (4, 11)


@pytest.mark.stored_values
def test_distance_nodes_cache_round_trips_and_refuses_a_damaged_file(tmp_path, monkeypatch):
    """The cached comoving distances are astropy's, bit for bit; a damaged cache file is recomputed."""
    import glob

    from memforecast.physics import params

    monkeypatch.setenv("MEMFORECAST_CACHE", str(tmp_path))
    computed = params.comoving_distance_nodes(use_cache=False)
    first = params.comoving_distance_nodes()  # computes and writes the cache
    (path,) = glob.glob(str(tmp_path / "tables" / "*.npy"))
    assert "astropy-" in path
    np.testing.assert_array_equal(first, computed)
    np.testing.assert_array_equal(params.comoving_distance_nodes(), computed)  # read back
    np.save(path, computed[:10])  # wrong length: recomputed, not used
    np.testing.assert_array_equal(params.comoving_distance_nodes(), computed)
    with open(path, "wb") as handle:
        handle.write(b"not a numpy file")
    np.testing.assert_array_equal(params.comoving_distance_nodes(), computed)
    np.testing.assert_array_equal(np.load(path), computed)  # and rewritten


@pytest.mark.stored_values
def test_distance_table_evaluates_scipys_spline_bit_for_bit(tmp_path, monkeypatch):
    """The cached spline coefficients, summed as scipy's PPoly does, give CubicSpline's values exactly
    (nodes, edges and 10^5 random redshifts), so a forecast needs no scipy import."""
    from scipy.interpolate import CubicSpline

    from memforecast.physics import params

    monkeypatch.setenv("MEMFORECAST_CACHE", str(tmp_path))
    params._spline.cache_clear()   # the coefficients this test computes, not a table made earlier in the process
    nodes = params._distance_table_nodes()
    spline = CubicSpline(nodes, params.comoving_distance_nodes(use_cache=False))
    np.testing.assert_array_equal(params.comoving_distance_spline(), spline.c)
    np.testing.assert_array_equal(params.comoving_distance_spline(), spline.c)  # read back from the cache
    rng = np.random.default_rng(8)
    z = np.concatenate([rng.uniform(0, 20, 50000), 10 ** rng.uniform(-8, 2, 50000), np.expm1(nodes[:20]),
                        np.expm1(nodes[-3:]), [0.0, params.DISTANCE_TABLE_Z_MAX]])
    z = z[z <= params.DISTANCE_TABLE_Z_MAX]
    np.testing.assert_array_equal(params.distance_from_redshift_table(z), (1 + z) * spline(np.log1p(z)))
