"""Data gaps: the rule against the direct SNR with the segment masked, the gap models, gap files, the forecast."""

import math

import numpy as np
import pandas as pd
import pytest
from conftest import require
from test_grid import small_grid  # noqa: F401  (the module's fixture: a small grid built here)

from memforecast.physics import gaps
from memforecast.constants import MSUN_S, YEAR_S
from memforecast.errors import InputError


# --- the rule against the direct masked SNR -------------------------------------------------------

@pytest.mark.parametrize("mass", [1e5, 1e6, 1e7])
def test_the_rule_matches_the_direct_snr_with_the_gap_masked(reference, mass):
    """A binary other than the profile's (q = 3, unequal spins): hour-long gaps over the merger, over the
    early inspiral and after the ringdown, direct masked SNRs against apply_rule."""
    require("pyseobnr")
    from memforecast.physics.snr import compute_snr, prepare_signal

    binary = dict(reference, mass_msun=mass, q=3.0, chi1z=0.6, chi2z=-0.3)
    signal = prepare_signal(q=3.0, chi1z=0.6, chi2z=-0.3)
    m_s = mass * MSUN_S
    t0, t1 = signal.times[0] * m_s, signal.times[-1] * m_s
    base = compute_snr(**binary)
    cases = {"merger": (-0.4 * abs(t0), 3 * 3600.0 + t1), "early": (t0 - 3600.0, 0.6 * t0),
             "after": (150 * m_s, t1 + 3600.0)}
    for name, gap in cases.items():
        direct = compute_snr(**binary, gaps_s=[gap])
        tot, mem, lost, touched = gaps.apply_rule(np.array([base.snr_tot]), np.array([base.snr_mem]), np.array([0.0]),
                                                  np.array([t0]), np.array([t1]), np.array([mass]),
                                                  [np.array([gap])], np.array([0]))
        assert touched[0]
        assert lost[0] == (name == "merger"), name
        if lost[0]:
            assert direct.snr_mem < 0.05 * base.snr_mem and mem[0] == 0
        else:
            assert direct.snr_mem == pytest.approx(base.snr_mem, rel=0.05) and mem[0] == base.snr_mem
        assert tot[0] / base.snr_tot == pytest.approx(direct.snr_tot / base.snr_tot, abs=0.1), name


def test_a_gap_outside_the_segment_changes_nothing_and_one_over_it_removes_everything(reference):
    require("pyseobnr")
    from memforecast.physics.snr import compute_snr

    base = compute_snr(**reference)
    far = compute_snr(**reference, gaps_s=[(1e5, 2e5)])
    assert (far.snr_tot, far.snr_mem) == (base.snr_tot, base.snr_mem)
    whole = compute_snr(**reference, gaps_s=[(-1e5, 1e5)])
    assert whole.snr_tot == 0 and whole.snr_mem == 0
    with pytest.raises(InputError, match="end after it starts"):
        compute_snr(**reference, gaps_s=[(10.0, 5.0)])


# --- gap models ------------------------------------------------------------------------------------

def test_the_named_model_reaches_its_duty_cycle_and_repoints_periodically():
    model = gaps.GAP_MODELS["lisa-gap-realistic"]
    assert 1 - model.covered_fraction == pytest.approx(0.830, abs=0.002)   # 1489.8 h of 8766 h
    duty = [gaps.duty_cycle(gaps.realise_model(model, 10, np.random.default_rng(s)), 10) for s in range(20)]
    # overlaps make the realised duty cycle higher than the sum's 0.830; Poisson counts spread it
    assert 0.83 < np.mean(duty) < 0.86 and np.std(duty) < 0.02
    one = gaps.realise_model(gaps.GapModel("r", "", (model.classes[0],)), 4, np.random.default_rng(1))
    assert one.shape[0] == 4 * 26 and np.allclose(np.diff(one[:, 0]), YEAR_S / 26)
    assert np.allclose(one[:, 1] - one[:, 0], 3.3 * 3600)


@pytest.mark.parametrize("target", [0.75, 0.9])
def test_duty_cycle_option_reaches_its_target_with_the_models_length_mix(target):
    setting = gaps.gap_setting(duty_cycle_target=target)
    duty = [gaps.duty_cycle(setting.realise(np.random.default_rng(s), 10), 10) for s in range(30)]
    assert np.mean(duty) == pytest.approx(target, abs=0.01)
    assert gaps.gap_setting(duty_cycle_target=1.0) is None
    with pytest.raises(InputError, match="fraction in"):
        gaps.gap_setting(duty_cycle_target=1.5)
    with pytest.raises(InputError, match="choose one"):
        gaps.gap_setting("lisa-gap-realistic", target)


def test_gap_files_are_read_and_bad_ones_refused_with_line_and_column(tmp_path):
    good = tmp_path / "g.csv"
    good.write_text("# planned\nstart_s,end_s\n100,200\n150,300\n1000,1001\n")
    assert np.array_equal(gaps.read_gap_file(str(good)), [[100, 300], [1000, 1001]])
    for text, message in [("a,b\n1,2\n", "lacks start_s and end_s"),
                          ("start_s,end_s\n1,2\n3,x\n", r"line 3, column 2 \(end_s\): 'x' is not a number"),
                          ("start_s,end_s\n5,2\n", "line 2: end_s 2.0 is not after start_s 5.0"),
                          ("start_s,end_s\n-1,2\n", "line 2, column 1"), ("", "empty")]:
        bad = tmp_path / "bad.csv"
        bad.write_text(text)
        with pytest.raises(InputError, match=message):
            gaps.read_gap_file(str(bad))
    with pytest.raises(InputError, match="no such gap model or file"):
        gaps.gap_setting(str(tmp_path / "missing.csv"))


def test_rule_handles_several_gaps_on_one_segment():
    """Two disjoint gaps on a 1e8 Msun segment remove the sum of their profile fractions."""
    mass, t0, t1 = 1e8, -574 * 1e8 * MSUN_S, 375 * 1e8 * MSUN_S
    g1, g2 = (t0 + 10.0, 0.6 * t0), (0.3 * t0, 0.2 * t0)
    one = [gaps.apply_rule([10.0], [1.0], np.array([0.0]), np.array([t0]), np.array([t1]), np.array([mass]),
                           [np.array([g])], np.array([0]))[0][0] for g in (g1, g2)]
    both = gaps.apply_rule([10.0], [1.0], np.array([0.0]), np.array([t0]), np.array([t1]), np.array([mass]),
                           [np.array([g1, g2])], np.array([0]))
    assert both[0][0] ** 2 == pytest.approx(100 - (100 - one[0] ** 2) - (100 - one[1] ** 2))
    assert not both[2][0] and both[3][0]


# --- the forecast ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def gap_catalog(tmp_path_factory):
    """A model inside the small grid's range: 4 one-year files of 150 events."""
    rng = np.random.default_rng(5)
    root = tmp_path_factory.mktemp("gapcat")
    (root / "inside").mkdir()
    for year in range(4):
        m = 10 ** rng.uniform(5.0, 7.0, 150)
        q = rng.uniform(1.6, 2.9, 150)
        pd.DataFrame({"z": rng.uniform(0.5, 3.0, 150), "m1": m * q / (1 + q), "m2": m / (1 + q),
                      "chi1z": rng.uniform(0.05, 0.45, 150), "chi2z": rng.uniform(-0.25, 0.25, 150)}).to_parquet(
            root / "inside" / f"year_{year}.parquet")
    return str(root)


def test_forecast_with_gaps(small_grid, gap_catalog, tmp_path):  # noqa: F811
    from memforecast.population.catalogs import load_models
    from memforecast.population.forecast import run_forecasts
    from memforecast.grid import load_grid

    grid, models = load_grid(small_grid[0]), load_models(gap_catalog)
    plain = run_forecasts(models, grid, (2,), 200, seed=3, processes=1).results[0]
    empty = tmp_path / "none.csv"
    empty.write_text("start_s,end_s\n")
    no_gap = run_forecasts(models, grid, (2,), 200, seed=3, processes=1, gaps=gaps.gap_setting(str(empty))).results[0]
    for key in ("n_detected", "n_snr_mem_gt_3", "max_snr_mem"):
        assert np.array_equal(no_gap.per_universe[key], plain.per_universe[key]), key
    full = tmp_path / "all.csv"
    full.write_text(f"start_s,end_s\n0,{3 * YEAR_S}\n")
    dark = run_forecasts(models, grid, (2,), 50, seed=3, processes=1, gaps=gaps.gap_setting(str(full))).results[0]
    assert np.all(dark.per_universe["max_snr_mem"] == 0) and dark.summary["gaps"]["gap_duty_cycle_mean"] == 0
    # only a segment's part before the mission's start (t_c within hours of 0) is left to be detected with
    assert dark.per_universe["n_detected"].sum() < 0.01 * plain.per_universe["n_detected"][:50].sum()
    real = run_forecasts(models, grid, (2,), 200, seed=3, processes=1,
                         gaps=gaps.gap_setting("lisa-gap-realistic")).results[0]
    g = real.summary["gaps"]
    assert g["nogap_mem_gt_3"] == plain.per_universe["n_snr_mem_gt_3"].sum()
    lost = g["gap_mem_gt_3_lost_fraction"]
    # about 1 - duty cycle of the loud memories, within the binomial spread and a little more for the longer segments
    assert 1 - g["gap_duty_cycle_mean"] - 0.03 < lost < 1 - g["gap_duty_cycle_mean"] + 0.05
    again = run_forecasts(models, grid, (2,), 200, seed=3, processes=1,
                          gaps=gaps.gap_setting("lisa-gap-realistic")).results[0]
    assert again.summary == real.summary
