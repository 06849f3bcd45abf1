"""The oscillatory-only SNR from the lookups (SNRGrid.evaluate_osc, snr_osc) and the orphan-memory count."""

import math

import numpy as np
import pytest

from memforecast.grid import load_grid
from memforecast.physics.params import REFERENCE_BINARY
from memforecast.physics.snr import compute_snr
from memforecast.population import stats
from memforecast.population.catalogs.readers import Catalogue, PopulationModel
from memforecast.population.forecast import forecast_model
from memforecast.population.universes import prepare_population, simulate


@pytest.fixture(scope="module")
def grid():
    return load_grid()


def random_binaries(rng, n, grid):
    """Binaries over the grid's range (detector-frame mass log-uniform), isotropic sky and inclination."""
    lo, hi = np.log10(grid.mass_range_msun)
    return dict(mass_msun=10 ** rng.uniform(lo, hi, n), q=rng.uniform(1, 9, n), chi1z=rng.uniform(-0.9, 0.9, n),
                chi2z=rng.uniform(-0.9, 0.9, n), distance_mpc=10 ** rng.uniform(3, 5, n),
                inclination=np.arccos(rng.uniform(-1, 1, n)), phase=rng.uniform(0, 2 * math.pi, n),
                psi=rng.uniform(0, math.pi, n), ra=rng.uniform(0, 2 * math.pi, n),
                dec=np.arcsin(rng.uniform(-1, 1, n)), t_c=rng.uniform(0, 1e8, n))


def light_model(n_files=4, events_per_file=60, name="light"):
    """Light binaries (3-7e4 Msun in the detector frame) at z 0.3-2, where orphan memories happen."""
    rng = np.random.default_rng(11)
    years = []
    for f in range(n_files):
        n = events_per_file
        z = rng.uniform(0.3, 2.0, n)
        q = rng.uniform(1, 3, n)
        total = 10 ** rng.uniform(4.45, 4.85, n) / (1 + z)
        m2 = total / (1 + q)
        years.append(Catalogue(path=f"{f}", z=z, m1=q * m2, m2=m2, chi1z=rng.uniform(0.0, 0.9, n),
                               chi2z=rng.uniform(0.0, 0.9, n), n_read=n))
    return PopulationModel(name=name, directory="", years=years)


def test_face_on_binaries_have_no_memory_and_snr_osc_is_snr_tot_bit_for_bit(grid):
    """At iota = 0 (and pi) the memory's coefficient sin^2 iota vanishes: SNR_mem = 0 and SNR_osc = SNR_tot, exactly,
    in the one-shot and the two-stage path."""
    b = random_binaries(np.random.default_rng(1), 400, grid)
    b["inclination"] = np.where(np.arange(400) % 2, 0.0, math.pi)
    tot, mem = grid.snr(**b)
    osc = grid.snr_osc(**b)
    assert np.all(mem == 0.0) and np.all(np.isfinite(tot))
    np.testing.assert_array_equal(osc, tot)


def test_snr_osc_lies_within_snr_mem_of_snr_tot_and_leaves_tot_and_mem_unchanged(grid):
    """The triangle inequality of the noise-weighted norm, |SNR_tot - SNR_osc| <= SNR_mem <= SNR_tot + SNR_osc, at random
    binaries; the one-shot SNR_osc is the two-stage one bit for bit; SNR_tot, SNR_mem are the same bits before and after
    (the oscillatory tables are a copy: the memory's harmonics of the main tables stay)."""
    b = random_binaries(np.random.default_rng(2), 3000, grid)
    tot, mem = grid.snr(**b)
    osc = grid.snr_osc(**b)
    assert np.isfinite(osc).all() and np.all(osc > 0)
    slack = 1e-5 * tot  # float32 forms
    assert np.all(np.abs(tot - osc) <= mem + slack)
    assert np.all(mem <= tot + osc + slack)
    assert np.any(mem > 1e-2 * tot)  # some loud memories: the inequality is tested where it binds
    tot_again, mem_again = grid.snr(**b)
    np.testing.assert_array_equal(tot_again, tot)
    np.testing.assert_array_equal(mem_again, mem)
    memory = grid.mode_m == 0.0
    assert np.any(grid.extrinsic_tables.harm_p[memory] != 0.0) and np.all(grid.oscillatory_tables.harm_p[memory] == 0)
    from memforecast.physics.response import equatorial_to_ecliptic

    lon, lat = equatorial_to_ecliptic(b["ra"], b["dec"])
    prepared = grid.prepare(b["mass_msun"], b["q"], b["chi1z"], b["chi2z"])
    order = np.random.default_rng(3).permutation(3000)  # any order of the draws
    osc2 = grid.evaluate_osc(prepared, order, b["distance_mpc"][order], b["inclination"][order], b["phase"][order],
                             b["psi"][order], lon[order], lat[order], b["t_c"][order])
    np.testing.assert_array_equal(osc2, osc[order])


@pytest.mark.parametrize("mass, inclination", [(1e6, REFERENCE_BINARY["inclination"]), (4e4, 1.4), (3e7, 0.7)])
def test_snr_osc_agrees_with_the_direct_computation(grid, mass, inclination):
    """The grid's SNR_osc against compute_snr's (the direct, independent value) within the grid's accuracy (SNR_tot's
    targets: 3 % at most), at light, reference and heavy masses."""
    b = dict(REFERENCE_BINARY, mass_msun=mass, inclination=inclination)
    direct = compute_snr(**b)
    osc = float(grid.snr_osc(**b))
    tot, mem = (float(v) for v in grid.snr(**b))
    assert osc == pytest.approx(direct.snr_osc, rel=0.03)
    assert tot == pytest.approx(direct.snr_tot, rel=0.03)
    # the memory's share of SNR_tot is what makes an orphan: light binaries have far the largest
    assert (direct.snr_mem / direct.snr_osc > 0.05) == (mass < 1e5)


class EveryDrawOsc:
    """The grid, with :meth:`evaluate` also computing SNR_osc of every draw it is given (kept in ``osc``)."""

    def __init__(self, grid):
        self.grid, self.osc = grid, []

    def __getattr__(self, name):
        return getattr(self.grid, name)

    def evaluate(self, *args, **angles):
        self.osc.append(self.grid.evaluate_osc(*args, **angles))
        return self.grid.evaluate(*args, **angles)


def test_orphan_count_is_the_brute_count_over_every_draw(grid):
    """Per universe, n_orphan of the streamed forecast equals a brute count over every draw of the batch path, with
    SNR_osc computed for every draw (not only those with SNR_mem > 3, as the forecast does); there are orphans."""
    population = prepare_population(light_model(), grid)
    universes = 120
    result = forecast_model(population, grid, 2, universes, seed=4, orderings=5)
    spy = EveryDrawOsc(grid)
    brute = np.zeros(universes, dtype=np.int64)
    loud = 0
    for batch, osc in zip(simulate(population, spy, 2, universes, seed=4, file_major=False), spy.osc):
        computed = batch.snr_mem > 3
        np.testing.assert_array_equal(np.isfinite(batch.snr_osc), computed)  # the second pass: those draws only
        np.testing.assert_array_equal(batch.snr_osc[computed], osc[computed])  # the same bits in any blocks
        orphan = (batch.snr_mem > 3) & (osc < 8)
        brute[batch.first:batch.first + batch.n_universes] += np.bincount(batch.universe[orphan],
                                                                          minlength=batch.n_universes)
        loud += int(np.count_nonzero(computed))
    assert len(spy.osc) == -(-universes // 50)
    np.testing.assert_array_equal(result.per_universe["n_orphan"], brute)
    assert brute.sum() > 20 and loud > brute.sum()
    med, lo, hi = stats.quantiles(brute)
    assert (result.summary["n_orphan_median"], result.summary["n_orphan_lo"],
            result.summary["n_orphan_hi"]) == (med, lo, hi)
