"""Catalogue readers (formats, validation with counted drops) and the synthetic presets."""

import math
import os
import shutil

import numpy as np
import pytest

from memforecast.runtime.moved import new_name
from conftest import needs
from scipy import stats as sps

from memforecast.population.catalogs import (CatalogueError, PRESETS, default_catalog_root, load_models,
                                             parse_column_map, read_catalogue, read_model)
from memforecast.population.catalogs import synthetic
from memforecast.population.catalogs.readers import PARQUET_COLUMNS, read_parquet_columns
from memforecast.runtime.provenance import CATALOGUE_RTOL, SNR_RTOL

LDC_HEADER = "z m1 m2 a1 a2 thS1 thS2 phS1 phS2\n"


def write_text(path, rows, header=LDC_HEADER):
    with open(path, "w") as handle:
        if header:
            handle.write(header)
        for row in rows:
            handle.write(" ".join(f"{v!r}" for v in row) + "\n")
    return str(path)


def test_ldc_text_header_gives_aligned_spin_a_cos_theta(tmp_path):
    rows = [(1.5, 2e5, 1e5, 0.9, 0.5, 0.3, 2.0, 0.1, 0.2), (3.0, 4e6, 3e6, 0.2, 0.7, 1.2, 0.0, 0.0, 0.0)]
    cat = read_catalogue(write_text(tmp_path / "y.txt", rows))
    np.testing.assert_allclose(cat.chi1z, [0.9 * math.cos(0.3), 0.2 * math.cos(1.2)])
    np.testing.assert_allclose(cat.chi2z, [0.5 * math.cos(2.0), 0.7])
    np.testing.assert_array_equal(cat.z, [1.5, 3.0])
    assert cat.n_read == 2 and not cat.dropped and cat.swapped == 0


def test_header_with_hash_and_comment_lines(tmp_path):
    path = tmp_path / "y.dat"
    path.write_text("# z m1 m2 chi1z chi2z\n# a comment\n1.0 3e5 1e5 0.1 -0.2\n")
    cat = read_catalogue(str(path))
    assert cat.n_read == 1 and cat.chi2z[0] == pytest.approx(-0.2)


def test_headerless_text_needs_a_column_map(tmp_path):
    rows = [(2e5, 1e5, 1.5, 0.3, 0.0, 0.4, 1.0)]
    path = write_text(tmp_path / "y.txt", rows, header=None)
    with pytest.raises(CatalogueError, match="`columns=z=0,"):
        read_catalogue(path)
    columns = parse_column_map("m1=0,m2=1,z=2,a1=3,thS1=4,a2=5,thS2=6")
    cat = read_catalogue(path, columns=columns)
    assert cat.z[0] == 1.5 and cat.m1[0] == 2e5
    assert cat.chi1z[0] == pytest.approx(0.3) and cat.chi2z[0] == pytest.approx(0.4 * math.cos(1.0))
    with pytest.raises(CatalogueError, match="index 9"):
        read_catalogue(path, columns={"z": 9, "m1": 0, "m2": 1})
    with pytest.raises(CatalogueError, match="NAME=INDEX"):
        parse_column_map("z:0")


def test_vector_spins_are_flattened_to_z_and_their_norm_checked(tmp_path):
    path = tmp_path / "v.txt"
    path.write_text("z m1 m2 chi1x chi1y chi1z chi2x chi2y chi2z\n"
                    "1 2e5 1e5 0.3 0.4 0.5 0 0 -0.1\n"
                    "1 2e5 1e5 0.8 0.0 0.7 0 0 0.1\n")  # |chi1| = 1.063: dropped
    cat = read_catalogue(str(path))
    np.testing.assert_allclose(cat.chi1z, [0.5])
    np.testing.assert_allclose(cat.chi2z, [-0.1])
    assert cat.dropped == {"spin_above_1": 1}


def test_parquet_round_trip_keeps_data_and_metadata(tmp_path):
    rng = np.random.default_rng(1)
    events = synthetic.sample_year(PRESETS["heavy-short-sn"], rng)
    path = str(tmp_path / "y.parquet")
    synthetic.write_year(path, events, {"synthetic": True, "note": "x"})
    cat = read_catalogue(path)
    for name in PARQUET_COLUMNS:
        np.testing.assert_array_equal(getattr(cat, name), events[name])
    assert cat.meta == {"synthetic": True, "note": "x"}


@pytest.mark.parametrize("text,needle", [
    ("z m1 a1 a2 thS1 thS2\n1 2e5 0.1 0.1 0 0\n", r"y.dat: missing column\(s\) \['m2'\]"),
    ("z m1 m2 a1 thS1\n1 2e5 1e5 0.1 0\n", "y.dat: no spin columns for black hole 2"),
    ("z m1 m2 a1 a2 thS1 thS2 label\n1 2e5 1e5 0.1 0.2 0 0 ab\n\n# note\n2 3e5 oops 0.1 0.2 0 0 cd\n",
     r"y.dat: line 5, column 3 \('m2', used as m2\): 'oops' is not a number"),
    ("z m1 m2 a1 a2 thS1 thS2\n1 2e5 1e5 0.1 0.2 0\n", r"y.dat: line 2 has 6 columns, the header \(line 1\) has 7"),
])
def test_bad_text_is_an_error_naming_file_line_and_column(tmp_path, text, needle):
    path = tmp_path / "y.dat"
    path.write_text(text)
    with pytest.raises(CatalogueError, match=needle):
        read_catalogue(str(path))


FAULTS = [
    ((1.0, math.nan, 1e5, 0.1, 0.1, 0.0, 0.0, 0, 0), "non_finite"),
    ((1.0, 2e5, -1e5, 0.1, 0.1, 0.0, 0.0, 0, 0), "non_positive_mass"),
    ((1.0, 0.0, 1e5, 0.1, 0.1, 0.0, 0.0, 0, 0), "non_positive_mass"),
    ((0.0, 2e5, 1e5, 0.1, 0.1, 0.0, 0.0, 0, 0), "non_positive_redshift"),
    ((1.0, 2e5, 1e5, 1.2, 0.1, 0.0, 0.0, 0, 0), "spin_above_1"),
]
GOOD = (2.0, 3e5, 1e5, 0.5, 0.2, 0.1, 0.2, 0, 0)


@pytest.mark.parametrize("row,reason", FAULTS)
def test_each_fault_is_dropped_and_counted_or_refused_in_strict_mode(tmp_path, row, reason):
    path = write_text(tmp_path / "f.txt", [GOOD, row, GOOD])
    cat = read_catalogue(path)
    assert cat.dropped == {reason: 1}
    assert len(cat) == 2 and cat.n_read == 3
    with pytest.raises(CatalogueError, match=reason):
        read_catalogue(path, strict=True)


def test_swapped_masses_are_swapped_with_their_spins_and_counted(tmp_path):
    path = write_text(tmp_path / "s.txt", [(1.0, 1e5, 4e5, 0.2, 0.9, 0.0, 0.0, 0, 0), GOOD])
    cat = read_catalogue(path)
    assert cat.swapped == 1 and not cat.dropped
    assert cat.m1[0] == 4e5 and cat.m2[0] == 1e5
    assert cat.chi1z[0] == pytest.approx(0.9) and cat.chi2z[0] == pytest.approx(0.2)
    assert np.all(cat.m1 >= cat.m2)


def test_model_directory_and_selection(tmp_path):
    for name in ("a", "b"):
        os.makedirs(tmp_path / name)
        for year in range(3):
            write_text(tmp_path / name / f"{year}.txt", [GOOD, (1.0, 1e5, 4e5, 0.2, 0.9, 0.0, 0.0, 0, 0)])
    (tmp_path / "a" / "README.md").write_text("not a catalogue")
    models = load_models(str(tmp_path))
    assert [m.name for m in models] == ["a", "b"]
    assert models[0].n_files == 3 and models[0].n_swapped == 3 and not models[0].synthetic
    assert [m.name for m in load_models(str(tmp_path), names=["b"])] == ["b"]
    with pytest.raises(CatalogueError, match="no model"):
        load_models(str(tmp_path), names=["c"])
    with pytest.raises(CatalogueError, match="no such catalogue directory"):
        read_model(str(tmp_path / "missing"))


# --- synthetic presets ---------------------------------------------------------------

def test_presets_cover_the_eight_scenarios():
    expected = {f"{s}-{d}-{f}" for s in ("light", "heavy") for d in ("short", "delays") for f in ("sn", "nosn")}
    assert set(PRESETS) == expected
    for p in PRESETS.values():
        assert p.name == f"{p.seeds}-{p.delays}-{'sn' if p.sn_feedback else 'nosn'}"


def test_shipped_presets_are_synthetic_with_at_least_20_years():
    models = load_models()
    assert sorted(m.name for m in models) == sorted(PRESETS)
    for m in models:
        assert m.synthetic and "(synthetic)" in m.label
        assert m.n_files >= 20
        assert m.meta["rate_per_year"] == PRESETS[m.name].rate_per_year


def test_the_calibration_sentence_follows_the_record():
    """Every target and the grid of the record, and nothing else, are named; the shipped files, the README
    and catalogs/README.md carry the sentence of the installed record."""
    record = synthetic.CALIBRATION
    sentence = synthetic.calibration_sentence()
    for key, words in synthetic.CALIBRATION_TARGETS.items():
        assert (words in sentence) == (key in record["targets"]), key
    assert record["grid"] in sentence
    assert synthetic.calibration_sentence({"targets": ["population_table"], "grid": None}) == (
        f"The population models are synthetic presets fitted to {synthetic.CALIBRATION_TARGETS['population_table']}"
        ", not the Barausse et al. catalogues.")
    models = load_models()
    assert sorted(m.name for m in models) == sorted(PRESETS)
    for m in models:
        assert m.years[0].meta["calibration"] == synthetic.calibration_summary()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for page in ("README.md", "catalogs/README.md"):
        with open(os.path.join(root, page)) as f:
            assert sentence in " ".join(f.read().split()), page


def test_the_calibration_record_belongs_to_the_table_and_meets_its_windows():
    """The record was written with PRESET_TABLE (one expectation per preset) and, at the fit's own expectation
    level, meets Table V within its window and keeps the paper's order of the short and delayed curves;
    Table I's expected counts lie within the count window."""
    record = synthetic.CALIBRATION
    assert set(record["targets"]) == set(synthetic.CALIBRATION_TARGETS)
    assert set(record["expected"]) == set(PRESETS)
    fraction, events = synthetic.COUNT_TOLERANCE
    for name, expected in record["expected"].items():
        for key, (median, _, _) in synthetic.PAPER_POPULATION_TABLE[name].items():
            assert abs(expected[key] - median) <= max(fraction * median, events), (name, key)
        for x, paper in synthetic.PAPER_MAX_SNR_TABLE[name].items():
            assert abs(expected[f"p_max_snr_mem_gt_{x}"] - paper) <= synthetic.MAX_SNR_TOLERANCE, (name, x)
    p = {name: {x: e[f"p_max_snr_mem_gt_{x}"] for x in synthetic.PAPER_MAX_SNR_LEVELS}
         for name, e in record["expected"].items()}
    assert not synthetic.max_snr_order_violations(p)
    assert synthetic.ORDERED_PAIRS and all(pair[0].replace("short", "delays") == pair[1]
                                           for pair in synthetic.ORDERED_PAIRS)


def test_order_violations_are_found_where_the_paper_orders_the_curves():
    """Swapping a pair's curves inverts every level where the paper's differ, and nothing else."""
    p = {name: dict(row) for name, row in synthetic.PAPER_MAX_SNR_TABLE.items()}
    assert synthetic.max_snr_order_violations(p) == []
    p["heavy-short-sn"], p["heavy-delays-sn"] = p["heavy-delays-sn"], p["heavy-short-sn"]
    found = synthetic.max_snr_order_violations(p)
    paper = synthetic.PAPER_MAX_SNR_TABLE
    assert [v[2] for v in found] == [x for x in synthetic.PAPER_MAX_SNR_LEVELS
                                     if paper["heavy-short-sn"][x] != paper["heavy-delays-sn"][x]]


REGENERATED = ("heavy-short-sn", "light-delays-nosn")
REGENERATED_YEARS = 4


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    """The first files of two presets as ``synth-catalogs`` regenerates them, and the shipped ones."""
    fresh, shipped = tmp_path_factory.mktemp("fresh"), tmp_path_factory.mktemp("shipped")
    for name in REGENERATED:
        synthetic.write_preset(PRESETS[name], str(fresh), n_years=REGENERATED_YEARS)
        os.makedirs(shipped / name)
        for year in range(REGENERATED_YEARS):
            f = synthetic.year_file_name(year)
            shutil.copy(os.path.join(default_catalog_root(), name, f), shipped / name / f)
    return fresh, shipped


@pytest.mark.stored_values
@pytest.mark.parametrize("name", REGENERATED)
def test_shipped_files_regenerate_within_the_contract(tmp_path, regenerated, name):
    """On any CPU the regenerated values are the shipped ones within CATALOGUE_RTOL (an AVX-512 CPU
    and an AVX2 one differ in the last bit of ~3 % of values: docs/reproducibility.md §2); on one
    machine a second regeneration gives the same bits."""
    fresh, shipped = regenerated
    for year in range(REGENERATED_YEARS):
        path = os.path.join(name, synthetic.year_file_name(year))
        ours, ours_meta = read_parquet_columns(str(fresh / path))
        theirs, theirs_meta = read_parquet_columns(str(shipped / path))
        for column in PARQUET_COLUMNS:
            assert ours[column].size == theirs[column].size
            np.testing.assert_allclose(ours[column], theirs[column], rtol=CATALOGUE_RTOL, atol=CATALOGUE_RTOL,
                                       err_msg=f"{path} {column}")
        for key in ("preset", "seed", "year", "synthetic"):
            assert ours_meta[key] == theirs_meta[key]
        # the shipped files name the generator by its path of release 0.1 (memforecast.catalogs...), the same function
        assert ours_meta["generator"] == (new_name(theirs_meta["generator"]) or theirs_meta["generator"])
    synthetic.write_preset(PRESETS[name], str(tmp_path), n_years=1)   # again, on this machine: the same bits
    first = os.path.join(name, synthetic.year_file_name(0))
    again, ours = (read_parquet_columns(str(root / first))[0] for root in (tmp_path, fresh))
    for column in PARQUET_COLUMNS:
        np.testing.assert_array_equal(again[column], ours[column])


@pytest.mark.stored_values
def test_a_forecast_on_regenerated_presets_gives_the_shipped_files_counts(regenerated):
    """The counts of the contract: the same forecast on regenerated and on shipped files."""
    from memforecast.population.forecast import run_forecasts
    from memforecast.grid import load_grid

    fresh, shipped = regenerated
    grid = load_grid()
    runs = [run_forecasts(load_models(str(root)), grid, (2,), 300, seed=0, processes=1) for root in (fresh, shipped)]
    for ours, theirs in zip(*(run.results for run in runs)):
        assert ours.model.name == theirs.model.name
        assert ours.per_universe["n_detected"].sum() > 0
        for key, values in theirs.per_universe.items():
            if key.startswith(("n_", "bf_")):
                np.testing.assert_array_equal(ours.per_universe[key], values, err_msg=key)
            else:
                np.testing.assert_allclose(ours.per_universe[key], values, rtol=SNR_RTOL, err_msg=key)


def test_redshift_sampler_follows_the_truncated_gamma_law():
    rng = np.random.default_rng(3)
    z = synthetic.sample_redshift(rng, 20000, 2.0, 3.0, 10.0)
    assert z.max() <= 10.0 and z.min() > 0
    law = sps.gamma(3.0, scale=3.0)
    cdf = lambda x: law.cdf(x) / law.cdf(10.0)  # noqa: E731
    assert sps.kstest(z, cdf).pvalue > 0.01


def test_mass_ratio_sampler_follows_the_power_law():
    rng = np.random.default_rng(4)
    q = synthetic.sample_mass_ratio(rng, 20000, 1.5, 20.0)
    norm = 1 - 20.0 ** -0.5
    assert sps.kstest(q, lambda x: (1 - np.asarray(x) ** -0.5) / norm).pvalue > 0.01
    assert q.min() >= 1 and q.max() <= 20


def test_tilts_isotropic_or_nearly_aligned():
    rng = np.random.default_rng(5)
    iso = synthetic.sample_tilt_cosine(rng, 20000, aligned=False, scale=0.1)
    assert sps.kstest(iso, sps.uniform(-1, 2).cdf).pvalue > 0.01
    aligned = synthetic.sample_tilt_cosine(rng, 20000, aligned=True, scale=0.1)
    assert np.mean(1 - aligned) == pytest.approx(0.1, rel=0.03) and aligned.min() >= -1


def test_log_density_is_the_density_sample_year_draws():
    """Importance reweighting (the calibration's principle) with log_density: draws of one preset,
    weighted by p_B / p_A, reproduce a second preset's (mass-redshift correlated) expectations drawn
    directly, and the weights average to 1."""
    from dataclasses import replace

    a = PRESETS["heavy-short-sn"]
    b = replace(a, z_power=2.0, z_scale=2.1, log10_mass_mean=5.9, log10_mass_sd=0.55, log10_mass_z_slope=-0.8,
                q_power=2.0)
    rng = np.random.default_rng(6)
    draws = synthetic.sample_year(replace(a, rate_per_year=2e5), rng)
    direct = synthetic.sample_year(replace(b, rate_per_year=2e5), rng)

    def coordinates(ev):
        total = ev["m1"] + ev["m2"]
        return ev["z"], np.log10(total), ev["m1"] / ev["m2"]

    za, ma, qa = coordinates(draws)
    w = np.exp(synthetic.log_density(b, za, ma, qa) - synthetic.log_density(a, za, ma, qa))
    assert w.mean() == pytest.approx(1.0, abs=0.02)
    zb, mb, qb = coordinates(direct)
    low_z_heavy = lambda z, m: (z < 2) & (m > 6.5)  # noqa: E731
    for f_a, f_b in ((za, zb), (ma, mb), (qa > 10, qb > 10), (low_z_heavy(za, ma), low_z_heavy(zb, mb))):
        assert np.mean(w * f_a) == pytest.approx(np.mean(f_b), rel=0.04, abs=2e-3)
    # the correlation: with a negative slope the mean mass falls with redshift
    assert np.mean(mb[zb > 5]) < np.mean(mb[zb < 1]) - 0.4


def test_a_block_of_years_is_one_stratified_sample_of_the_law():
    """sample_block: round(20 rate) events in all; each margin stratified (the count with q > 10 is
    within a few events of its expectation, where independent draws scatter by ~sqrt(n p)); yearly
    counts multinomial, not equal."""
    preset = PRESETS["heavy-short-sn"]
    years = synthetic.sample_block(preset, synthetic.preset_rng(preset.name, 0))
    n = round(preset.rate_per_year * synthetic.YEARS_PER_BLOCK)
    counts = np.array([y["z"].size for y in years])
    assert len(years) == synthetic.YEARS_PER_BLOCK and counts.sum() == n
    assert counts.std() > 0.3 * np.sqrt(n / len(years))       # multinomial scatter, ~sqrt(rate)
    q = np.concatenate([y["m1"] / y["m2"] for y in years])
    b, q_max = preset.q_power, preset.q_max
    p_above_10 = (10.0 ** (1 - b) - q_max ** (1 - b)) / (1 - q_max ** (1 - b))
    assert abs(np.sum(q > 10) - n * p_above_10) < 5 < 0.2 * np.sqrt(n * p_above_10)
    z = np.concatenate([y["z"] for y in years])
    law = sps.gamma(preset.z_power + 1, scale=preset.z_scale)
    # Kolmogorov statistic far below the ~0.9 / sqrt(n) of independent draws
    assert sps.kstest(z, lambda x: law.cdf(x) / law.cdf(preset.z_max)).statistic < 0.3 / np.sqrt(n)


# --- catalogues as people hold them: LDC / Barausse text with mixed columns, compression, Parquet types ---

#: An LDC / Barausse-style MBHB header: 28 columns, the 20th (index 19) a 3-character label.
LDC28_HEADER = ("z", "m1", "m2", "a1", "a2", "thS1", "thS2", "phS1", "phS2", "thL", "phL", "thN", "phN",
                "tc", "phic", "DL", "Mc", "eta", "psi", "seed", "t_delay", "m_halo", "Mgal", "fgas",
                "n_merger", "f_Edd", "Mdot", "type")


def ldc_year(rng, n):
    """``n`` events of a 28-column LDC-style year: rows of strings, with the numeric truth of the used columns."""
    z = rng.uniform(0.5, 12.0, n)
    m1, m2 = 10 ** rng.uniform(4, 7, n), 10 ** rng.uniform(4, 7, n)   # some m1 < m2: swapped and counted
    a1, a2 = rng.uniform(0, 0.99, n), rng.uniform(0, 0.99, n)
    th1, th2 = np.arccos(rng.uniform(-1, 1, n)), np.arccos(rng.uniform(-1, 1, n))
    rows = []
    for i in range(n):
        values = [z[i], m1[i], m2[i], a1[i], a2[i], th1[i], th2[i]] + list(rng.uniform(0, 6, 12))
        label = rng.choice(["PL3", "Q3d", "nod"])
        tail = list(rng.uniform(0, 1, 7)) + [int(rng.integers(1, 4))]
        rows.append([repr(float(v)) for v in values] + [label] + [repr(float(v)) for v in tail[:-1]] + [str(tail[-1])])
    truth = dict(z=z, m1=np.maximum(m1, m2), m2=np.minimum(m1, m2),
                 chi1z=np.where(m1 >= m2, a1 * np.cos(th1), a2 * np.cos(th2)),
                 chi2z=np.where(m1 >= m2, a2 * np.cos(th2), a1 * np.cos(th1)), swapped=int(np.sum(m1 < m2)))
    return rows, truth


def write_ldc_model(directory, rng, counts, gzip_years=(), delimiter=" "):
    """A model directory of LDC-style years (``counts`` events each); years in ``gzip_years`` are gzipped.

    Returns the truth per file name.
    """
    import gzip

    os.makedirs(directory, exist_ok=True)
    truths = {}
    for year, n in enumerate(counts):
        rows, truth = ldc_year(rng, n)
        text = "# " + delimiter.join(LDC28_HEADER) + "\n" + "".join(delimiter.join(r) + "\n" for r in rows)
        name = f"MBHB_year{year:02d}.dat"
        if year in gzip_years:
            name += ".gz"
            with gzip.open(os.path.join(directory, name), "wt") as handle:
                handle.write(text)
        else:
            with open(os.path.join(directory, name), "w") as handle:
                handle.write(text)
        truths[name] = truth
    return truths


def test_ldc_model_directory_with_a_string_column_gzip_and_an_empty_year_is_read_whole(tmp_path):
    """28 columns with a 3-character label as the 20th, one year gzipped, one header-only: every file and event."""
    rng = np.random.default_rng(28)
    counts = [7, 3, 0, 5, 9, 1, 4, 6, 2, 8]
    truths = write_ldc_model(tmp_path / "ldc-model", rng, counts, gzip_years=(4,))
    assert sum(name.endswith(".gz") for name in truths) == 1
    header = open(tmp_path / "ldc-model" / "MBHB_year00.dat").readline().split()
    assert len(header) == 29 and header[20] == "seed"            # '#' + 28 names; the 20th is the label
    model = read_model(str(tmp_path / "ldc-model"))
    assert model.n_files == len(counts) == 10
    assert model.n_read == sum(counts) == 45
    assert [len(c) for c in model.years] == counts and not model.dropped()
    assert model.n_swapped == sum(t["swapped"] for t in truths.values()) > 0
    for cat in model.years:
        truth = truths[os.path.basename(cat.path)]
        for name in PARQUET_COLUMNS:
            np.testing.assert_allclose(getattr(cat, name), truth[name], rtol=1e-15, atol=1e-15)


def test_comma_separated_and_bz2_xz_read_like_whitespace(tmp_path):
    import bz2
    import lzma

    rng = np.random.default_rng(2)
    rows, truth = ldc_year(rng, 5)
    text = ",".join(LDC28_HEADER) + "\n" + "".join(",".join(r) + "\n" for r in rows)
    (tmp_path / "y.csv").write_text(text)
    with bz2.open(tmp_path / "y.csv.bz2", "wt") as handle:
        handle.write(text)
    with lzma.open(tmp_path / "y.txt.xz", "wt") as handle:
        handle.write(text)
    for name in ("y.csv", "y.csv.bz2", "y.txt.xz"):
        cat = read_catalogue(str(tmp_path / name))
        np.testing.assert_allclose(cat.z, truth["z"], rtol=1e-15)
        np.testing.assert_allclose(cat.chi2z, truth["chi2z"], rtol=1e-15, atol=1e-15)


def test_header_only_file_is_a_year_with_no_mergers(tmp_path):
    path = tmp_path / "y.dat"
    path.write_text(" ".join(LDC28_HEADER) + "\n")
    cat = read_catalogue(str(path))
    assert len(cat) == 0 and cat.n_read == 0 and not cat.dropped
    path.write_text("# MBHB catalogue, model Q3-d, year 7\n# " + " ".join(LDC28_HEADER) + "\n")
    assert len(read_catalogue(str(path))) == 0
    path.write_text("")
    with pytest.raises(CatalogueError, match="empty"):
        read_catalogue(str(path))


def test_column_map_renames_header_columns_and_declares_detector_frame(tmp_path):
    path = tmp_path / "release.txt"
    path.write_text("Redshift RedshiftedMass1 RedshiftedMass2 Spin1 Spin2 Label\n"
                    "1.0 4e6 2e6 0.5 -0.25 abc\n3.0 8e5 1.2e6 0.1 0.2 xyz\n")
    columns = parse_column_map("z=Redshift,m1=RedshiftedMass1,m2=RedshiftedMass2,chi1z=Spin1,chi2z=Spin2,"
                               "frame=detector")
    cat = read_catalogue(str(path), columns=columns)
    np.testing.assert_allclose(cat.m1, [2e6, 3e5])            # m_det / (1 + z), then swapped where m1 < m2
    np.testing.assert_allclose(cat.m2, [1e6, 2e5])
    np.testing.assert_allclose(cat.chi1z, [0.5, 0.2])
    assert cat.swapped == 1
    source = read_catalogue(str(path), columns={k: v for k, v in columns.items() if k != "frame"})
    np.testing.assert_allclose(source.m1, [4e6, 1.2e6])
    with pytest.raises(CatalogueError, match="frame='comoving'"):
        parse_column_map("frame=comoving")
    with pytest.raises(CatalogueError, match="'mass1' is not a catalogue column"):
        parse_column_map("mass1=M1")
    with pytest.raises(CatalogueError, match=r"release.txt: column map names 'M1' for 'm1'"):
        read_catalogue(str(path), columns={"m1": "M1"})




def test_strict_mode_names_the_files_line_number(tmp_path):
    path = tmp_path / "y.dat"
    path.write_text("# z m1 m2 chi1z chi2z\n# a comment\n1 2e5 1e5 0.1 0.2\n\n2 -3e5 1e5 0.1 0.2\n")
    assert read_catalogue(str(path)).dropped == {"non_positive_mass": 1}
    with pytest.raises(CatalogueError, match=r"y.dat: line 5 fails the check 'non_positive_mass'"):
        read_catalogue(str(path), strict=True)


def test_every_file_in_a_model_directory_is_read_or_named(tmp_path):
    model = tmp_path / "m"
    model.mkdir()
    write_text(model / "a.dat", [GOOD])
    (model / "b.fits").write_bytes(b"SIMPLE")
    (model / "c.parquet.gz").write_bytes(b"x")
    with pytest.raises(CatalogueError, match=r"b\.fits, c\.parquet\.gz are not catalogue files \(accepted: .*\.gz"):
        read_model(str(model))
    only_gz = tmp_path / "g"
    only_gz.mkdir()
    (only_gz / "y.bin.gz").write_bytes(b"x")
    with pytest.raises(CatalogueError, match=r"y\.bin\.gz is not a catalogue file \(accepted: \*\.parquet, \*\.pq, \*\.h5"):
        load_models(str(only_gz))
    (model / "b.fits").unlink()
    (model / "c.parquet.gz").unlink()
    (model / "README.md").write_text("the model")
    loaded = read_model(str(model))
    assert loaded.n_files == 1 and loaded.skipped == {"README.md": "documentation"}


def test_a_corrupt_gzip_file_is_named(tmp_path):
    (tmp_path / "y.dat.gz").write_bytes(b"\x1f\x8b\x08 truncated")
    with pytest.raises(CatalogueError, match=r"y.dat.gz: cannot be read or decompressed"):
        read_catalogue(str(tmp_path / "y.dat.gz"))


@pytest.mark.parametrize("column,values,needle", [
    ("label", ["ab", "cd"], None),                                                 # unused: never matters
    ("z", ["1.0", "x"], r"column 'z' \(used as z\) has type (string|large_string)"),
    ("chi1z", [[0.1, 0.2, 0.3], [0.0, 0.0, 0.1]], r"column 'chi1z' \(used as chi1z\) has type list"),
    ("z", np.array(["2020-01-01", "2021-01-01"], dtype="datetime64[ns]"), r"column 'z' .* has type timestamp"),
])
def test_parquet_columns_are_checked_by_type(tmp_path, column, values, needle):
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = {"z": [1.0, 2.0], "m1": [2e5, 3e5], "m2": [1e5, 1e5], "chi1z": [0.1, 0.2], "chi2z": [0.0, 0.3]}
    data[column] = values
    path = str(tmp_path / "y.parquet")
    pq.write_table(pa.table(data), path)
    if needle is None:
        assert len(read_catalogue(path)) == 2
    else:
        with pytest.raises(CatalogueError, match=r"y.parquet: " + needle):
            read_catalogue(path)


def test_parquet_nulls_and_a_byte_order_mark_are_handled(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = str(tmp_path / "y.parquet")
    pq.write_table(pa.table({"z": pa.array([1.0, None]), "m1": [2e5, 3e5], "m2": [1e5, 1e5],
                             "chi1z": pa.array([None, None], type=pa.null()), "chi2z": [0.0, 0.3]}), path)
    assert read_catalogue(path).dropped == {"non_finite": 2}
    text = tmp_path / "bom.csv"
    text.write_bytes("\ufeffz,m1,m2,chi1z,chi2z\r\n1,2e5,1e5,0.1,0.2\r\n".encode("utf-8"))
    assert read_catalogue(str(text)).z.tolist() == [1.0]


@needs("h5py")
def test_hdf5_compound_table_and_column_groups(tmp_path):
    import h5py

    rows = np.array([(1.0, 4e6, 2e6, 0.5, -0.25, b"abc"), (3.0, 8e5, 1.2e6, 0.1, 0.2, b"xyz")],
                    dtype=[("Redshift", "f8"), ("Mass1", "f8"), ("Mass2", "f8"), ("Spin1", "f8"), ("Spin2", "f8"),
                           ("Label", "S3")])
    path = str(tmp_path / "cat.h5")
    with h5py.File(path, "w") as handle:
        handle.create_dataset("sky/mbhb/cat", data=rows)
    columns = parse_column_map("z=Redshift,m1=Mass1,m2=Mass2,chi1z=Spin1,chi2z=Spin2,frame=detector")
    cat = read_catalogue(path, columns=columns)
    np.testing.assert_allclose(cat.m1, [2e6, 3e5]) and np.testing.assert_allclose(cat.chi2z, [-0.25, 0.1])
    assert cat.swapped == 1
    with pytest.raises(CatalogueError, match=r"column 'Label' \(used as z\) has type \|S3"):
        read_catalogue(path, columns={**columns, "z": "Label"})
    with h5py.File(path, "a") as handle:
        group = handle.create_group("other")
        for name, values in (("z", [1.0]), ("m1", [2e5]), ("m2", [1e5]), ("chi1z", [0.1]), ("chi2z", [0.0])):
            group.create_dataset(name, data=values)
    with pytest.raises(CatalogueError, match=r"2 tables \(/other, /sky/mbhb/cat\); choose one with `columns=table"):
        read_catalogue(path, columns=columns)
    assert read_catalogue(path, columns={"table": "other"}).m1.tolist() == [2e5]


def test_hdf5_without_h5py_says_what_to_install(tmp_path, monkeypatch):
    import sys

    from memforecast.errors import MissingDependencyError

    (tmp_path / "cat.h5").write_bytes(b"\x89HDF\r\n\x1a\n")
    monkeypatch.setitem(sys.modules, "h5py", None)
    with pytest.raises(MissingDependencyError, match="needs h5py"):
        read_catalogue(str(tmp_path / "cat.h5"))


@pytest.mark.parametrize("record", [b'{"preset": "heavy"}', b"[1, 2]", b"not json"])
def test_parquet_generator_metadata_of_the_wrong_shape_is_refused_with_the_file(tmp_path, record):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from memforecast.population.catalogs.readers import CATALOGUE_META_KEY, CatalogueError, read_catalogue

    table = pa.table({"z": [1.0, 2.0], "m1": [2e6, 3e6], "m2": [1e6, 1e6], "chi1z": [0.1, 0.2], "chi2z": [0.0, 0.3]})
    path = tmp_path / "year_000.parquet"
    pq.write_table(table.replace_schema_metadata({CATALOGUE_META_KEY: record}), path)
    with pytest.raises(CatalogueError, match=r"year_000\.parquet: schema metadata 'memforecast.catalogue'"):
        read_catalogue(str(path))
