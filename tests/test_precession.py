"""The precession study (issue 32, items 3-4): tilt distributions, the study's machinery and its invariances.

Until the precessing backends are in memforecast the machinery runs with an aligned model and
``tilts="aligned"``, where the precessing binary *is* its flattened twin: every ratio must be exactly 1
and the corrected tables the aligned ones, which must be the forecast's own.  The tests of a tilted
study skip, naming what is missing, until ``SEOBNRv5PHM`` is a waveform model here.
"""

import json
import math
import os

import numpy as np
import pytest

import memforecast as mf
from memforecast.errors import InputError
from memforecast.physics.waveforms import available_models
from memforecast.population import precession, stats, tilts
from memforecast.report.precession_outputs import PRECESSION_FILES
from memforecast.runtime.executors import ProcessExecutor, SerialExecutor

PRECESSING = "SEOBNRv5PHM"
needs_precessing = pytest.mark.skipif(PRECESSING not in available_models(),
                                      reason=f"needs the precessing backend {PRECESSING} (issue 32 item 2), "
                                             "not in this memforecast yet")
#: A small study: one preset, few universes, only the loudest events.
SMALL = dict(years=(4,), universes=20, seed=3, threshold=25.0, orientations=1)


@pytest.fixture(scope="module")
def model():
    return mf.load_models(names=["heavy-delays-sn"])[0]


@pytest.fixture(scope="module")
def grid():
    return mf.load_grid("default")


@pytest.fixture(scope="module")
def aligned_study(model, grid):
    return precession.precession_study([model], grid, "SEOBNRv5HM", "aligned", executor=SerialExecutor(), **SMALL)


# --- the tilt distributions ------------------------------------------------------------------------------------

def test_aligned_tilts_are_the_catalogue_z_spins():
    chi_z = np.array([0.3, -0.7, 0.0])
    v = tilts.spin_vectors(chi_z, np.abs(chi_z), "aligned", None, None)
    assert np.array_equal(v[:, 2], chi_z) and not v[:, :2].any()


@pytest.mark.parametrize("name, low, high", [("wet", np.cos(np.deg2rad(10.0)), 1.0), ("isotropic", -1.0, 1.0)])
def test_tilted_spins_keep_their_magnitude_and_follow_their_law(name, low, high):
    from scipy import stats as sps

    n = 20000
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 0.99, n)
    v = tilts.spin_vectors(a, a, name, rng.random(n), rng.random(n))
    assert np.allclose(np.linalg.norm(v, axis=1), a, rtol=1e-12, atol=1e-15)
    cos = v[:, 2] / a
    assert cos.min() >= low - 1e-12 and cos.max() <= high + 1e-12
    assert sps.kstest(cos, sps.uniform(low, high - low).cdf).pvalue > 1e-3  # uniform on the cap / sphere
    phi = np.arctan2(v[:, 1], v[:, 0]) % (2 * np.pi)
    assert sps.kstest(phi, sps.uniform(0, 2 * np.pi).cdf).pvalue > 1e-3
    assert np.rad2deg(tilts.tilt_angles(v)).max() <= (10.0 + 1e-9 if name == "wet" else 180.0)


def test_tilt_streams_are_seeded_per_model_file_and_distribution():
    chi = np.linspace(-0.9, 0.9, 7)
    one = tilts.file_spin_vectors(5, "m", "isotropic", 2, chi, chi)
    assert all(np.array_equal(a, b) for a, b in zip(one, tilts.file_spin_vectors(5, "m", "isotropic", 2, chi, chi)))
    for other in ((6, "m", "isotropic", 2), (5, "n", "isotropic", 2), (5, "m", "isotropic", 3), (5, "m", "wet", 2)):
        assert not np.array_equal(one[0], tilts.file_spin_vectors(*other, chi, chi)[0])


def test_chi_p_limits():
    """Schmidt et al. 2015: chi_p is chi1's in-plane part when chi2 has none; equal masses weigh both alike."""
    chi1, chi2 = np.array([[0.6, 0.0, 0.3]]), np.array([[0.0, 0.0, 0.5]])
    assert tilts.chi_p(3.0, chi1, chi2)[0] == pytest.approx(0.6)
    assert tilts.chi_p(1.0, chi2, np.array([[0.0, 0.8, 0.0]]))[0] == pytest.approx(0.8)
    # q = 2: q' = 1/2, weight (1/2)(2 + 3)/(4 + 3/2) = 5/11
    assert tilts.chi_p(2.0, chi2, np.array([[0.0, 0.8, 0.0]]))[0] == pytest.approx(0.8 * 5 / 11)
    assert tilts.chi_p(2.0, chi2, chi2)[0] == 0.0


def test_a_tilted_population_is_flattened_without_touching_the_files(model):
    flat, vectors = precession.flattened_model(model, "isotropic", 0)
    assert flat is not model and flat.name == model.name
    for cat, new, (v1, v2) in zip(model.years[:5], flat.years[:5], vectors[:5]):
        assert np.array_equal(new.chi1z, v1[:, 2]) and np.array_equal(new.chi2z, v2[:, 2])
        assert np.allclose(np.linalg.norm(v1, axis=1), np.abs(cat.chi1z), rtol=1e-12, atol=1e-15)
        assert np.array_equal(new.m1, cat.m1) and np.array_equal(new.z, cat.z)
    same, _ = precession.flattened_model(model, "aligned", 0)
    assert same is model


# --- refusals ----------------------------------------------------------------------------------------------------

def test_a_tilted_study_with_an_aligned_model_is_refused(model, grid):
    with pytest.raises(InputError, match="aligned-spin model: it takes z spins only") as caught:
        precession.precession_study([model], grid, "SEOBNRv5HM", "wet", **SMALL)
    assert {"model", "tilts"} <= set(caught.value.parameters)
    with pytest.raises(InputError, match="not a tilt distribution"):
        precession.precession_study([model], grid, "SEOBNRv5HM", "tilted", **SMALL)
    with pytest.raises(InputError, match="not a waveform model"):
        precession.precession_study([model], grid, "SEOBNRv9", "aligned", **SMALL)
    with pytest.raises(InputError, match="z spins only"):
        precession.direct_snrs(1e6, 2.0, (0.1, 0.0, 0.3), (0.0, 0.0, 0.0), 1e4, {}, "SEOBNRv5HM")


def test_the_cli_names_bad_tilts_and_models(tmp_path, capsys):
    from memforecast.cli import main

    assert main(["precession", "--tilts", "sideways", "--out", str(tmp_path / "a")]) == 2
    assert "--tilts sideways: choose one of aligned, wet, isotropic" in capsys.readouterr().err
    assert main(["precession", "--model", "SEOBNRv5HM", "--tilts", "isotropic", "--out", str(tmp_path / "b")]) == 2
    assert "aligned-spin model" in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "a") and not os.path.exists(tmp_path / "b")


# --- the invariance: aligned spins, aligned model --------------------------------------------------------------

def test_aligned_study_gives_ratio_one_and_the_forecast_itself(aligned_study, model, grid):
    events = aligned_study.events
    assert len(events) > 0 and (events["error"] == "").all()
    assert (events["ratio_tot"] == 1.0).all() and (events["ratio_mem"] == 1.0).all()
    assert (events["max_snr_mem_grid"] > SMALL["threshold"]).all()
    f = aligned_study.forecast.set_index("spins").drop(columns=["detected_draws_corrected_fraction"])
    assert f.loc["aligned"].equals(f.loc["precessing"])
    # the aligned rows are `forecast`'s own numbers, bit for bit
    run = mf.run_forecasts([model], grid, years=[4], universes=SMALL["universes"], seed=SMALL["seed"])
    summary = run.results[0].summary
    for key in precession.TABLE_I_KEYS:
        for part in ("median", "lo", "hi"):
            assert f.loc["aligned", f"{key}_{part}"] == summary[f"{key}_{part}"]
    for x in stats.STATISTICS.max_snr_levels:
        assert f.loc["aligned", f"p_max_snr_mem_gt_{x}"] == summary[f"p_max_snr_mem_gt_{x}"]
    m = aligned_study.summary["models"][model.name]
    assert m["n_events_computed"] == len(events) and m["n_failed"] == 0
    assert m["largest_unstudied_snr_mem"] <= SMALL["threshold"]
    assert m["threshold_safe"] is False  # 1 x 25 is not below the cut of 3: said, not hidden
    bins = m["ratio_dependence"]
    for column in ("q", "chi_p", "tilt1_deg"):  # every event in one bin of each; aligned: ratio 1 in each
        assert sum(b["n"] for b in bins[column]) == len(events)
        assert all(b["ratio_mem_median"] == 1.0 for b in bins[column] if b["n"])


def test_direct_snr_of_a_study_is_compute_snr(aligned_study):
    row = aligned_study.events.iloc[0]
    angles = precession.event_orientations(SMALL["seed"], "heavy-delays-sn", row["file"], row["row"], 1)
    angles = {k: v[0] for k, v in angles.items()}
    r = mf.compute_snr(row["mass_msun"], row["q"], row["chi1z"], row["chi2z"], row["distance_mpc"], **angles)
    assert (row["snr_tot_aligned"], row["snr_mem_aligned"]) == pytest.approx((r.snr_tot, r.snr_mem), rel=1e-12)


def test_scaling_a_ratio_moves_the_counts_it_should(model, grid):
    """Ratios applied per event: doubling SNR_mem of every event of a universe doubles its largest SNR_mem."""
    flat, _ = precession.flattened_model(model, "aligned", 0)
    population = precession.prepare_population(flat, grid)
    n = population.mass_msun.size
    args = (population, grid, 4, 20, 1, "mean", 50)
    base = precession._forecast(*args).summary
    same = precession._forecast(*args, ratios=(np.ones(n), np.ones(n))).summary
    assert base == same
    louder = precession._forecast(*args, ratios=(np.ones(n), np.full(n, 2.0))).summary
    assert louder["n_detected_median"] == base["n_detected_median"]
    assert louder["n_snr_mem_gt_5_median"] >= base["n_snr_mem_gt_5_median"]
    assert louder["p_max_snr_mem_gt_40"] >= base["p_max_snr_mem_gt_20"] - 1e-12  # max doubled: P(2 max > 40) = P(max > 20)
    assert louder["p_max_snr_mem_gt_40"] == base["p_max_snr_mem_gt_20"]


# --- resuming -----------------------------------------------------------------------------------------------------

class Counting(SerialExecutor):
    def __init__(self):
        self.jobs = 0

    def run(self, jobs, on_result=None, while_waiting=None):
        self.jobs += len(jobs)
        return super().run(jobs, on_result=on_result)


def test_an_interrupted_study_continues_where_it_stopped(model, grid, tmp_path, aligned_study):
    parts = tmp_path / "parts"
    first = precession.precession_study([model], grid, "SEOBNRv5HM", "aligned", executor=SerialExecutor(),
                                        parts_dir=str(parts), **SMALL)
    stored = sorted(p for p in os.listdir(parts / model.name) if p.startswith("event-"))
    assert len(stored) == len(first.events)
    for name in stored[: len(stored) // 2]:  # as if killed half-way
        os.remove(parts / model.name / name)
    counting = Counting()
    again = precession.precession_study([model], grid, "SEOBNRv5HM", "aligned", executor=counting,
                                        parts_dir=str(parts), **SMALL)
    serial_here = min(2, len(stored) // 2)  # the timed events run here, not on the executor
    assert counting.jobs == len(stored) // 2 - serial_here
    assert again.summary["n_events_stored_before"] == len(stored) - len(stored) // 2
    cols = [c for c in precession.EVENT_COLUMNS if c != "seconds"]
    assert again.events[cols].equals(first.events[cols]) and again.forecast.equals(first.forecast)
    with pytest.raises(InputError, match="another precession study") as caught:
        precession.precession_study([model], grid, "SEOBNRv5HM", "aligned", executor=SerialExecutor(),
                                    parts_dir=str(parts), **{**SMALL, "threshold": 30.0})
    assert "threshold" in str(caught.value)


def test_processes_give_the_serial_numbers(model, grid, aligned_study):
    on_processes = precession.precession_study([model], grid, "SEOBNRv5HM", "aligned", executor=ProcessExecutor(2),
                                               **SMALL)
    cols = [c for c in precession.EVENT_COLUMNS if c != "seconds"]
    assert on_processes.events[cols].equals(aligned_study.events[cols])
    assert on_processes.forecast.equals(aligned_study.forecast)


def test_a_dask_client_gives_the_serial_numbers(model, grid, aligned_study):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        on_dask = precession.precession_study([model], grid, "SEOBNRv5HM", "aligned", executor=client, **SMALL)
    cols = [c for c in precession.EVENT_COLUMNS if c != "seconds"]
    assert on_dask.events[cols].equals(aligned_study.events[cols])
    assert on_dask.forecast.equals(aligned_study.forecast)
    assert "DaskExecutor" in on_dask.summary["executor"]


def test_the_command_writes_its_tables_and_removes_its_parts(tmp_path, capsys):
    from memforecast.cli import main

    out = tmp_path / "study"
    assert main(["precession", "--model", "SEOBNRv5HM", "--tilts", "aligned", "--population", "heavy-delays-sn",
                 "--years", "4", "--universes", "20", "--seed", "3", "--threshold", "25", "--orientations", "1",
                 "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "s per event measured here" in captured.err
    import pandas as pd

    files = set(os.listdir(out))
    assert set(PRECESSION_FILES) <= files and {"systematics.csv", "systematics.md", "systematics.json"} <= files
    systematics = pd.read_csv(out / "systematics.csv")
    assert (systematics["detected[default]"] == systematics["detected[default+precessing:aligned:SEOBNRv5HM]"]).all()
    events = pd.read_csv(out / "precession.csv")
    assert (events["ratio_mem"] == 1.0).all()
    table = pd.read_csv(out / "precession_forecast.csv")
    assert set(table["spins"]) == {"aligned", "precessing"} and set(table["years"]) == {4}
    record = json.loads((out / "precession.json").read_text())
    assert record["models"]["heavy-delays-sn"]["n_events_computed"] == len(events)
    assert not os.path.exists(str(out) + ".parts")


# --- once the precessing backend is here ------------------------------------------------------------------------

@needs_precessing
def test_zero_in_plane_spins_give_the_flattened_binary():
    angles = dict(inclination=1.0, phase=0.3, psi=0.2, ecliptic_longitude=1.0, ecliptic_latitude=0.3, t_c=0.0)
    out = precession.event_precession(dict(mass_msun=1e6, q=1.5, distance_mpc=1e4, chi1=[0, 0, 0.4],
                                           chi2=[0, 0, 0.4], model=PRECESSING,
                                           orientations={k: [v] for k, v in angles.items()}))
    assert out["error"] == "" and out["ratio_mem"] == 1.0 and out["ratio_tot"] == 1.0


@needs_precessing
@pytest.mark.slow
@pytest.mark.parametrize("name", ["wet", "isotropic"])
def test_a_tiny_tilted_study_runs(model, grid, name):
    study = precession.precession_study([model], grid, PRECESSING, name, executor=ProcessExecutor(2),
                                        **{**SMALL, "threshold": 40.0})
    e = study.events
    assert len(e) > 0 and (e["error"] == "").all()
    assert np.isfinite(e["ratio_mem"]).all() and (e["ratio_mem"] > 0).all()
    if name == "isotropic":  # tilted spins change the memory (the quick check: -13 to -42 %)
        assert (abs(e["ratio_mem"] - 1) > 1e-3).any()
    assert (e["tilt1_deg"] <= (10 + 1e-6 if name == "wet" else 180)).all()
    m = study.summary["models"][model.name]
    assert m["threshold_safe"] == (m["ratio_mem"]["max"] * 40.0 < precession.MEMORY_CUT)
    assert math.isfinite(m["ratio_mem"]["median"])


# --- spin vectors from catalogues (item 3) ----------------------------------------------------------------------

def _write(path, header, rows):
    path.write_text(" ".join(header) + "\n" + "\n".join(" ".join(f"{v:.9g}" for v in row) for row in rows) + "\n")
    return str(path)


def test_ldc_columns_keep_the_in_plane_spin_and_flatten_as_before(tmp_path):
    from memforecast.population.catalogs import read_catalogue

    rows = [(1.0, 6e5, 4e5, 0.9, 0.5, 0.3, 2.0, 0.4, 1.0), (2.0, 1e5, 3e5, 0.2, 0.7, 1.2, 0.1, 2.9, 5.0)]
    path = _write(tmp_path / "ldc.txt", ["z", "m1", "m2", "a1", "a2", "thS1", "thS2", "thL", "phL"], rows)
    cat = read_catalogue(path)
    a1, a2, t1, t2 = (np.array([r[i] for r in rows]) for i in (3, 4, 5, 6))
    # the z spins as before (chi = a cos thS), the second event swapped (m1 < m2)
    assert np.allclose(cat.chi1z, [a1[0] * np.cos(t1[0]), a2[1] * np.cos(t2[1])], rtol=1e-8)
    assert np.allclose(cat.spins["perp1"], [a1[0] * np.sin(t1[0]), a2[1] * np.sin(t2[1])], rtol=1e-8)
    assert np.allclose(cat.spins["magnitude2"], [a2[0], a1[1]], rtol=1e-8)
    assert np.isnan(cat.spins["azimuth1"]).all()  # no azimuth column: the study draws it (stated assumption)
    v1, v2 = tilts.file_spin_vectors(0, "m", "catalogue", 0, cat.chi1z, cat.chi2z, cat.spins)
    assert np.allclose(np.linalg.norm(v1, axis=1), cat.spins["magnitude1"], rtol=1e-12)
    assert np.array_equal(v1[:, 2], cat.chi1z) and np.array_equal(v2[:, 2], cat.chi2z)
    again = tilts.file_spin_vectors(0, "m", "catalogue", 0, cat.chi1z, cat.chi2z, cat.spins)
    assert np.array_equal(v1, again[0])


def test_vector_spins_keep_their_azimuth_and_z_spins_read_as_before(tmp_path):
    from memforecast.population.catalogs import read_catalogue

    path = _write(tmp_path / "vec.txt", ["z", "m1", "m2", "chi1x", "chi1y", "chi1z", "chi2z", "a1"],
                  [(1.0, 6e5, 4e5, 0.3, -0.4, 0.5, 0.2, math.sqrt(0.5))])
    cat = read_catalogue(path)
    assert cat.spins["azimuth1"][0] == pytest.approx(math.atan2(-0.4, 0.3))
    assert cat.spins["perp1"][0] == pytest.approx(0.5) and cat.spins["perp2"][0] == 0.0
    v1, _ = tilts.file_spin_vectors(0, "m", "catalogue", 0, cat.chi1z, cat.chi2z, cat.spins)
    assert np.allclose(v1[0], [0.3, -0.4, 0.5])
    plain = read_catalogue(_write(tmp_path / "z.txt", ["z", "m1", "m2", "chi1z", "chi2z"], [(1.0, 6e5, 4e5, 0.5, 0.2)]))
    assert plain.spins is None and plain.chi1z[0] == 0.5


@pytest.mark.parametrize("header, row, columns", [
    (["z", "m1", "m2", "chi1x", "chi1y", "chi1z", "chi2z", "a1"], (1.0, 6e5, 4e5, 0.3, 0.4, 0.5, 0.2, 0.9), "'a1'"),
    (["z", "m1", "m2", "chi1z", "chi2z", "a1", "thS1"], (1.0, 6e5, 4e5, 0.5, 0.2, 0.9, 0.1), "'chi1z'"),
])
def test_a_spin_given_twice_must_agree(tmp_path, header, row, columns):
    from memforecast.errors import CatalogueError
    from memforecast.population.catalogs import read_catalogue

    path = _write(tmp_path / "bad.txt", header, [row])
    with pytest.raises(CatalogueError, match="disagree for 1 of 1 events") as caught:
        read_catalogue(path)
    assert path in str(caught.value) and columns in str(caught.value) and "line 2" in str(caught.value)


def test_the_direction_of_l_is_known_but_not_read(tmp_path):
    from memforecast.population.catalogs import parse_column_map, read_catalogue

    path = _write(tmp_path / "l.txt", ["z", "m1", "m2", "chi1z", "chi2z", "thL", "phL"],
                  [(1.0, 6e5, 4e5, 0.5, 0.2, 95.0, 300.0)])
    assert read_catalogue(path).chi1z[0] == 0.5  # universes draw orientations: the file's own is not used
    assert parse_column_map("thL=5,phL=6") == {"thL": 5, "phL": 6}


def test_catalogue_tilts_with_an_aligned_model_refuse_in_plane_spins(tmp_path, grid):
    from memforecast.population.catalogs import read_model

    d = tmp_path / "tilted"
    d.mkdir()
    _write(d / "year_0.txt", ["z", "m1", "m2", "a1", "a2", "thS1", "thS2"], [(1.0, 6e5, 4e5, 0.9, 0.5, 0.3, 2.0)])
    with pytest.raises(InputError, match="aligned-spin model, but .*year_0.txt gives 1 spins chi1 with in-plane"):
        precession.precession_study([read_model(str(d))], grid, "SEOBNRv5HM", "catalogue", **SMALL)
