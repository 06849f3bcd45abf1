"""Forecast statistics against brute force and closed forms."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from memforecast.population import stats
from memforecast.physics.dispersion import DISPERSION_MODELS, dispersion_model
from memforecast.errors import InputError
from memforecast.population.universes import UniverseBatch


def test_amplitude_precision_law_and_its_inverse():
    # the rounded law 2.5 SNR^-1.1 (docs/physics.md §10: 8.11, 9.94, 12.9, 18.7, 35.0)
    np.testing.assert_allclose(stats.snr_for_precision([0.25, 0.20, 0.15, 0.10, 0.05]),
                               [8.11, 9.94, 12.9, 18.7, 35.0], rtol=3e-3)
    snr = np.array([3.0, 10.0, 50.0])
    np.testing.assert_allclose(stats.snr_for_precision(stats.amplitude_precision(snr)), snr)


def test_paper_spread_reproduces_table_III():
    """mean +- z sd = 2 with sd = k(M) SNR_mem gives the paper's thresholds (within 0.005)."""
    table = {1e5: (2.47, 3.73, 2.02, 4.55), 1e6: (2.36, 3.89, 1.87, 4.93), 1e7: (2.02, 4.55, 1.42, 6.48)}
    a = 1 / (2 * math.log(10))
    paper = dispersion_model("paper")
    for mass, expected in table.items():
        k = float(paper.sd(1.0, mass))
        assert not paper.held(mass)
        roots = []
        for z in (1, 2):
            for sign in (+1, -1):  # below: mean + z sd = 2; above: mean - z sd = 2
                roots.append((-sign * z * k + math.sqrt(k * k * z * z + 8 * a)) / (2 * a))
        np.testing.assert_allclose(roots, expected, atol=0.005)
    k = paper.sd(np.ones(3), [1e4, 3e6, 1e8])
    assert paper.held([1e4, 3e6, 1e8]).tolist() == [True, False, True]
    assert k[0] == 0.2747 and k[2] == 0.5495 and 0.3323 < k[1] < 0.5495
    # linear in log10 M between the measured masses: half-way in log10 M is the mean coefficient
    assert float(paper.sd(1.0, math.sqrt(1e6 * 1e7))) == pytest.approx((0.3323 + 0.5495) / 2, rel=1e-12)


def test_each_dispersion_model_has_its_closed_form_spread():
    """sd = 0, SNR_mem / ln 10 and k(M) SNR_mem: linear in SNR_mem, mass-free except for the paper's."""
    snr = np.array([0.5, 3.0, 12.0])
    assert set(DISPERSION_MODELS) == set(stats.BF_NOISE_MODELS) == {"mean", "gaussian", "paper"}
    np.testing.assert_array_equal(dispersion_model("mean").sd(snr, 1e6), 0.0)
    np.testing.assert_allclose(dispersion_model("gaussian").sd(snr, 1e6), snr / math.log(10), rtol=1e-15)
    np.testing.assert_allclose(dispersion_model("gaussian").sd(snr, 1e8), dispersion_model("gaussian").sd(snr, 1e4))
    np.testing.assert_allclose(dispersion_model("paper").sd(snr, 1e6), 0.3323 * snr, rtol=1e-12)
    assert dispersion_model(dispersion_model("paper")) is DISPERSION_MODELS["paper"]
    with pytest.raises(InputError, match="unknown Bayes-factor noise model 'lognormal'.*mean, gaussian, paper"):
        dispersion_model("lognormal")


def test_gaussian_draws_have_the_closed_form_mean_and_spread():
    rng = np.random.default_rng(2)
    snr = np.full(200_000, 4.0)
    draws, held = dispersion_model("gaussian").draw(snr, 1e6, rng)
    assert not held.any()
    assert draws.mean() == pytest.approx(16 / (2 * math.log(10)), abs=4 * (4 / math.log(10)) / math.sqrt(snr.size))
    assert draws.std() == pytest.approx(4 / math.log(10), rel=0.01)
    # the paper's spread at 1e7 Msun: sd = 0.5495 SNR_mem
    draws, _ = dispersion_model("paper").draw(snr, 1e7, rng)
    assert draws.std() == pytest.approx(0.5495 * 4, rel=0.01)
    state = rng.bit_generator.state
    mean_only, _ = dispersion_model("mean").draw(snr[:3], 1e6, rng)
    np.testing.assert_allclose(mean_only, 16 / (2 * math.log(10)))
    assert rng.bit_generator.state == state  # no scatter: no random numbers used
    _, held = dispersion_model("paper").draw(snr[:3], np.array([1e4, 1e6, 2e7]), rng)
    assert held.tolist() == [True, False, True]


def test_detection_probability_is_one_half_at_the_threshold():
    snr_at_2 = math.sqrt(4 * math.log(10))  # mean log10 B = 2
    for model in ("gaussian", "paper"):
        assert dispersion_model(model).detection_probability(snr_at_2, 1e6) == pytest.approx(0.5)
    assert dispersion_model("mean").detection_probability([3.0, 3.1], 1e6).tolist() == [0.0, 1.0]
    # one sigma above the threshold in the Gaussian model: mean - 2 = sd  <=>  s^2/(2 ln 10) - 2 = s/ln 10
    s = 1 + math.sqrt(1 + 4 * math.log(10))
    assert dispersion_model("gaussian").detection_probability(s, 1e6) == pytest.approx(0.8413447460685429)


def test_thresholds_are_the_closed_form_roots_of_each_model():
    """P(log10 B > 2) = Phi(-+z) at s with s^2/(2 ln 10) -+ z k s = 2, k the model's spread per unit SNR_mem."""
    ln10 = math.log(10)
    for name in ("mean", "gaussian", "paper"):
        for row in stats.detection_thresholds(name):
            k, z = row["spread_coefficient"], row["sigma"]
            assert k == pytest.approx(float(dispersion_model(name).sd(1.0, row["mass_msun"])))
            root = math.sqrt((z * k * ln10) ** 2 + 4 * ln10)
            assert row["below"] == pytest.approx(root - z * k * ln10, rel=1e-9)
            assert row["above"] == pytest.approx(root + z * k * ln10, rel=1e-9)
    assert {r["spread_coefficient"] for r in stats.detection_thresholds("mean")} == {0.0}


def test_a_new_dispersion_model_is_one_class_with_an_sd():
    """Drawing, detection probability and thresholds follow from sd alone: a constant sd of 0.5 in log10 B."""
    from scipy.special import ndtr

    from memforecast.physics.dispersion import DispersionModel

    class ConstantSpread(DispersionModel):
        name = "constant"

        def sd(self, snr_mem, mass_msun):
            return np.full(np.shape(snr_mem), 0.5)

    model, ln10 = ConstantSpread(), math.log(10)
    draws, held = model.draw(np.full(100_000, 3.0), 1e6, np.random.default_rng(5))
    assert not held.any() and draws.std() == pytest.approx(0.5, rel=0.02)
    assert draws.mean() == pytest.approx(9 / (2 * ln10), abs=4 * 0.5 / math.sqrt(draws.size))
    assert model.detection_probability(3.0, 1e6) == pytest.approx(ndtr((9 / (2 * ln10) - 2) / 0.5))
    rows = stats.detection_thresholds(model)
    assert len(rows) == len(stats.THRESHOLD_MASSES_MSUN) * len(stats.THRESHOLD_SIGMAS) > 0
    for row in rows:  # s^2 / (2 ln 10) = 2 -+ 0.5 z
        assert row["below"] == pytest.approx(math.sqrt(2 * ln10 * (2 - 0.5 * row["sigma"])), rel=1e-9)
        assert row["above"] == pytest.approx(math.sqrt(2 * ln10 * (2 + 0.5 * row["sigma"])), rel=1e-9)


def test_quantiles_match_numpy_and_propagate_infinity():
    rng = np.random.default_rng(1)
    x = rng.integers(0, 50, 999).astype(float)
    np.testing.assert_allclose(stats.quantiles(x), np.quantile(x, stats.QUANTILES))
    y = np.array([1.0, 2.0, 3.0, np.inf])
    assert stats.quantiles(y, (0.5,))[0] == 2.5
    assert stats.quantiles(y, (0.9,))[0] == math.inf
    assert stats.quantiles(np.array([np.inf] * 3), (0.5,))[0] == math.inf


def run_kernel(groups, n_orderings=4000, seed=1):
    offsets = np.concatenate([[0], np.cumsum([len(g) for g in groups])]).astype(np.int64)
    values = np.concatenate([np.asarray(g, dtype=float) for g in groups]) if groups else np.empty(0)
    seeds = np.arange(1, len(groups) + 1, dtype=np.uint64) * np.uint64(seed)
    out = np.empty(len(groups))
    stats.cumulative_bayes_factor_events(offsets, values, seeds, n_orderings, 2.0, out)
    return out


def test_cumulative_bayes_factor_known_expectations():
    n_ord = 20000
    out = run_kernel([[3.0, 3.0, 3.0], [1.5, 1.5, 0.0, 0.0], [0.5, 0.5], [], [2.5, 0.0, 0.0, 0.0, 0.0],
                      [1.0, 1.0, 1.0]], n_ord)
    assert out[0] == 1.0                       # any first event is enough
    # the second of 2 "good" items among n = 4 sits on average at 2 (n + 1) / 3
    assert out[1] == pytest.approx(10 / 3, abs=4 * 0.75 / math.sqrt(n_ord))
    assert out[2] == math.inf and out[3] == math.inf   # can never exceed 2
    # one good event among 5: mean position (n + 1) / 2 = 3
    assert out[4] == pytest.approx(3.0, abs=4 * 1.414 / math.sqrt(n_ord))
    assert out[5] == 3.0                       # needs all three (1 + 1 = 2 is not > 2)


def test_cumulative_bayes_factor_with_negative_terms_matches_brute_force():
    """Sampled orderings against an exact enumeration of all orderings."""
    import itertools

    values = [2.5, -1.0, 0.8, 0.9]
    exact = []
    for perm in itertools.permutations(values):
        c = np.cumsum(perm)
        exact.append(int(np.argmax(c > 2)) + 1)
    n_ord = 20000
    out = run_kernel([values], n_ord)
    assert out[0] == pytest.approx(np.mean(exact), abs=4 * np.std(exact) / math.sqrt(n_ord))
    # an ordering that never gets there makes the universe N/A
    assert run_kernel([[2.5, -1.0]], 200)[0] == math.inf


def hand_batch():
    """Three universes of hand-written draws (universe, snr_tot, snr_mem, snr_osc), and the events' masses.

    SNR_osc is NaN where a forecast does not compute it (SNR_mem <= 3), except one draw with SNR_mem 2.9 and
    SNR_osc 5 (not an orphan: its memory is not loud)."""
    nan = math.nan
    draws = [(0, 5.0, 0.5, nan), (0, 9.0, 2.9, 5.0), (0, 30.0, 5.5, 29.6), (0, 100.0, 40.0, 92.0),
             (1, 7.9, 3.5, 7.1), (1, 8.1, 3.0, 7.5), (1, 12.0, 1.0, nan),
             (2, 2.0, 0.1, nan)]
    u, tot, mem, osc = (np.array(c) for c in zip(*draws))
    batch = UniverseBatch(first=10, files=np.zeros((3, 1), dtype=int), universe=u.astype(np.int64),
                          event=np.arange(u.size), snr_tot=tot, snr_mem=mem, stats_seed=np.random.SeedSequence(0),
                          snr_osc=osc)
    return batch, np.full(u.size, 1e6)


def test_per_universe_counts_match_brute_force():
    batch, mass = hand_batch()
    out = stats.summarise_batch(batch, mass, "mean", orderings=1000)
    assert tuple(out) == stats.STATISTICS.per_universe_keys
    assert out["universe"].tolist() == [10, 11, 12]
    assert out["n_events"].tolist() == [4, 3, 1]
    assert out["n_detected"].tolist() == [3, 2, 0]         # SNR_tot > 8
    assert out["n_snr_mem_gt_3"].tolist() == [2, 1, 0]     # strict: 3.0 is not > 3
    assert out["n_snr_mem_gt_5"].tolist() == [2, 0, 0]
    assert out["n_precision_25"].tolist() == [1, 0, 0]     # SNR_mem >= 8.11
    assert out["n_precision_5"].tolist() == [1, 0, 0]      # SNR_mem >= 35.0
    assert out["n_orphan"].tolist() == [0, 1, 0]           # SNR_mem > 3 (strict) with SNR_osc < 8
    np.testing.assert_allclose(out["max_snr_mem"], [40.0, 3.5, 0.1])
    # universe 0: SNR_mem 40 alone has log10 B = 347, 5.5 alone 6.6, 2.9 alone 1.83:
    # the count is 1 unless the 2.9 event comes first, then 2: mean 1 + 1/3
    assert out["bf_events"][0] == pytest.approx(4 / 3, abs=0.06)
    # universe 1: detected SNR_mem 3.0 (log10 B 1.954) and 1.0 (0.217): together 2.17 > 2 -> 2
    assert out["bf_events"][1] == 2.0
    assert out["bf_events"][2] == math.inf


def test_an_orphan_cut_below_the_one_a_forecast_computes_snr_osc_above_is_refused():
    """A forecast computes SNR_osc only where SNR_mem > universes.OSC_MEMORY_SNR: a lower memory cut would miss orphans."""
    from memforecast.population.universes import OSC_MEMORY_SNR

    assert stats.STATISTICS.orphan.threshold == OSC_MEMORY_SNR == stats.ORPHAN_SNR[0]
    with pytest.raises(InputError, match="memory >= 3"):
        stats.orphan_count(2.5)
    assert stats.orphan_count(4.0, 6.0).mask(SimpleNamespace(snr_mem=np.array([4.5, 4.5, 3.5]),
                                                             snr_osc=np.array([5.0, 7.0, 1.0]))).tolist() == [
        True, False, False]


def test_summary_over_universes_matches_numpy():
    rng = np.random.default_rng(4)
    n = 1000
    per = {"universe": np.arange(n), "n_events": rng.poisson(50, n), "max_snr_mem": rng.exponential(10, n),
           "bf_events": np.where(rng.random(n) < 0.1, np.inf, rng.uniform(1, 5, n)),
           "n_bf_spread_held": np.zeros(n, dtype=int)}
    for count in stats.STATISTICS.counts:
        per[count.key] = rng.poisson(20, n)
    s = stats.summarise(per)
    for key in (c.key for c in stats.STATISTICS.counts):
        np.testing.assert_allclose([s[f"{key}_median"], s[f"{key}_lo"], s[f"{key}_hi"]],
                                   np.quantile(per[key], [0.5, 0.025, 0.975]))
    assert s["bf_never_fraction"] == pytest.approx(np.mean(np.isinf(per["bf_events"])))
    assert s["bf_events_hi"] == math.inf
    for x in stats.MAX_SNR_LEVELS:
        p = np.mean(per["max_snr_mem"] > x)
        assert s[f"p_max_snr_mem_gt_{x}"] == p
        assert s[f"p_max_snr_mem_gt_{x}_err"] == pytest.approx(math.sqrt(p * (1 - p) / n))
