"""Named grids: registry, cache, build on demand, refusal of damaged files, shared-draw systematics."""

import json
import os
import shutil

import pandas as pd
import pytest

from conftest import TINY_GRID_TOML

from memforecast.population.catalogs import default_catalog_root
from memforecast.cli import main
from memforecast.errors import InputError
from memforecast.grid import registry

TINY = TINY_GRID_TOML


@pytest.fixture
def empty_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(registry.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.fixture(scope="module")
def catalog(tmp_path_factory):
    """One shipped preset, 4 one-year files."""
    root = tmp_path_factory.mktemp("cat")
    name = "heavy-delays-sn"
    os.makedirs(root / name)
    for year in range(4):
        f = f"year_{year:03d}.parquet"
        shutil.copy(os.path.join(default_catalog_root(), name, f), root / name / f)
    return str(root)


def forecast(catalog, out, *extra):
    return main(["forecast", "--catalog", catalog, "--universes", "40", "--years", "2", "--orderings", "20",
                 "--out", str(out), "--no-progress", *extra])


def test_builtin_names_describe_their_assumptions(empty_cache):
    assert registry.names()[:8] == ["default", "galactic-4yr", "galactic-10yr", "galactic-4yr-onechannel", "modes-22",
                                    "phenomthm", "mrdv1", "sangria"]
    for name in registry.names():
        entry = registry.get(name)
        assert entry.description and "\n" not in entry.description
    assert registry.get("galactic-4yr").config.galactic and registry.get("galactic-4yr").config.observation_years == 4
    assert registry.get("galactic-10yr").config.observation_years == 10
    assert (registry.get("modes-22").config.modes, registry.get("modes-22").config.memory_terms) == ("22", "22")
    assert registry.get("phenomthm").config.waveform == "IMRPhenomTHM"
    for name in ("mrdv1", "sangria"):  # the instrument budget alone differs from the default
        config = registry.get(name).config
        assert config.instrument().budget == name and config.instrument().is_named
        assert {k: v for k, v in config.to_dict().items() if k != "noise_budget"} == registry.get("default").config.to_dict()
    # the default name is the shipped grid, built from the default configuration
    state = registry.status(registry.get("default"))
    assert state["state"] == "built" and os.path.samefile(state["path"], registry.shipped_default_path())
    with pytest.raises(InputError, match="unknown grid name 'nope'.*galactic-4yr"):
        registry.get("nope")


def test_wide_q_is_the_default_with_the_q_axis_to_30(empty_cache):
    wide, default = registry.get("wide-q").config, registry.get("default").config
    q, q_default = wide.axes()[1], default.axes()[1]
    assert q.max() == 30.0 and q_default.max() == 10.0
    assert list(q[: q_default.size]) == list(q_default)  # the default's nodes, then nodes above 10 only
    assert q[q_default.size:].min() > 10.0 and q.size > q_default.size
    # at about the default axis's top spacing (ratio of neighbours at most its largest, 1.4)
    assert (q[1:] / q[:-1]).max() <= (q_default[1:] / q_default[:-1]).max() + 1e-9
    assert {k: v for k, v in wide.to_dict().items() if k != "q"} == {
        k: v for k, v in default.to_dict().items() if k != "q"}
    assert "30" in registry.get("wide-q").description


def test_galactic_grids_name_their_convention(empty_cache):
    """galactic-4yr / -10yr are the TN convention; galactic-4yr-onechannel differs from galactic-4yr in it alone;
    a grid without the foreground carries no convention (the shipped default keeps its configuration)."""
    from memforecast.grid.build import GridConfig

    tn, one = registry.get("galactic-4yr").config, registry.get("galactic-4yr-onechannel").config
    assert tn.galactic_convention == registry.get("galactic-10yr").config.galactic_convention == "tn-6link"
    assert one.galactic_convention == "one-channel"
    assert {k: v for k, v in tn.to_dict().items() if v != one.to_dict()[k]} == {"galactic_convention": "tn-6link"}
    assert tn.digest() != one.digest()
    assert "galactic_convention" not in GridConfig().to_dict()
    assert "TN" in registry.get("galactic-4yr").description and "Karnesis" not in registry.get("galactic-4yr").description
    with pytest.raises(InputError, match="unknown Galactic convention 'six'"):
        GridConfig(galactic=True, galactic_convention="six")


def test_a_galactic_file_without_the_convention_is_read_as_one_channel(empty_cache):
    """Files written before the convention was recorded were built with the one-channel projection:
    their stored configuration matches galactic-4yr-onechannel, not galactic-4yr (which they are stale for)."""
    from memforecast.grid.interp import galactic_convention

    old = registry.get("galactic-4yr").config.to_dict()
    del old["galactic_convention"]
    meta = {"build": {"config": old}, "noise": {"galactic": True, "observation_years": 4.0, "tdi": "2.0"}}
    assert registry._stored_config(meta) == registry.get("galactic-4yr-onechannel").config.to_dict()
    assert registry._stored_config(meta) != registry.get("galactic-4yr").config.to_dict()
    assert galactic_convention(meta) == "one-channel"
    assert galactic_convention({"noise": {**meta["noise"], "galactic_convention": "tn-6link"}}) == "tn-6link"
    assert galactic_convention({"noise": {"galactic": False}}) is None


def test_cache_directory_follows_the_environment(empty_cache):
    assert registry.cache_dir() == str(empty_cache)
    assert registry.get("modes-22").path == os.path.join(str(empty_cache), "grids", "modes-22.parquet")


def test_unbuilt_name_gets_the_command_that_builds_it(empty_cache, catalog, tmp_path, capsys):
    assert forecast(catalog, tmp_path / "out", "--grid", "galactic-4yr", "--universes", "100") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "grid 'galactic-4yr' is not built yet: run `memforecast grids build galactic-4yr`" in err
    assert "--build-missing" in err
    assert not os.path.exists(registry.get("galactic-4yr").path)


def test_register_refuses_bad_names_and_configurations(empty_cache, tmp_path):
    good = tmp_path / "tiny.toml"
    good.write_text(TINY)
    with pytest.raises(InputError, match="built-in grid name"):
        registry.register("default", good)
    with pytest.raises(InputError, match="must be lower-case"):
        registry.register("My Grid", good)
    bad = tmp_path / "bad.toml"
    bad.write_text("colour = 3\n" + TINY)
    with pytest.raises(InputError, match="unknown grid configuration key"):
        registry.register("bad", bad)
    registry.register("tiny", good)
    with pytest.raises(InputError, match="already registered"):
        registry.register("tiny", good)
    assert "tiny" in registry.names()


@pytest.fixture(scope="module")
def tiny_cache(tmp_path_factory, catalog):
    """A cache with 'tiny' registered and built by `forecast --build-missing`, and the two forecasts' outputs."""
    pytest.importorskip("pyseobnr")
    pytest.importorskip("lisaorbits")
    root = tmp_path_factory.mktemp("tinycache")
    config = root / "tiny.toml"
    config.write_text(TINY)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(registry.CACHE_ENV, str(root / "cache"))
        assert main(["grids", "register", "tiny", str(config), "--description", "test grid"]) == 0
        assert forecast(catalog, root / "unbuilt", "--grid", "tiny") == 2
        assert not os.path.exists(registry.get("tiny").path)
        assert forecast(catalog, root / "first", "--grid", "tiny", "--build-missing") == 0
        path = registry.get("tiny").path
        first = (os.path.getmtime(path), open(registry.get("tiny").build_record_path).read())
        assert forecast(catalog, root / "second", "--grid", "tiny", "--build-missing") == 0
        second = (os.path.getmtime(path), open(registry.get("tiny").build_record_path).read())
        yield {"root": root, "config": config, "path": path, "first": first, "second": second, "mp": mp}


def test_build_missing_builds_caches_and_is_not_repeated(tiny_cache):
    assert tiny_cache["first"] == tiny_cache["second"]  # the second run used the cached file
    record = json.loads(tiny_cache["first"][1])
    assert record["name"] == "tiny" and record["build_seconds"] > 0
    a = json.load(open(tiny_cache["root"] / "first" / "forecast.json"))
    b = json.load(open(tiny_cache["root"] / "second" / "forecast.json"))
    assert a["data_checksum"] == b["data_checksum"]
    provenance = a["options"]["grid"]
    assert provenance["name"] == "tiny" and provenance["description"] == "test grid"
    assert provenance["data_checksum"] == record["data_checksum"] == a["grid"]["data_checksum"]
    assert provenance["config"]["q"] == [1.0, 4.0] and provenance["built"]["command"].startswith("memforecast grids")


def test_a_grid_of_an_older_build_revision_is_stale_and_names_the_rebuild(tiny_cache, capsys):
    """A cached grid whose numbers come from an older build code (here: its metadata says revision 1)
    is 'stale', never used: its numbers differ from what this memforecast builds from the same configuration."""
    from memforecast.grid.schema import BUILD_REVISION, GridFileError, build_revision, rewrite_metadata

    assert build_revision({}) == 1 and build_revision({"normalised_by": [0]}) == 2
    assert build_revision({"build_revision": 7, "normalised_by": [0]}) == 7
    built = registry.status(registry.get("tiny"))
    assert built["state"] == "built" and build_revision(registry._stored_meta(tiny_cache["path"])) == BUILD_REVISION
    registry.register("tiny-old", tiny_cache["config"], "tiny as an older memforecast built it")
    shutil.copyfile(tiny_cache["path"], registry.get("tiny-old").path)
    rewrite_metadata(registry.get("tiny-old").path, {"build_revision": BUILD_REVISION - 1})
    state = registry.status(registry.get("tiny-old"))
    assert state["state"] == "stale" and f"build revision {BUILD_REVISION - 1}" in state["stale_because"]
    with pytest.raises(GridFileError, match=r"older memforecast .* rebuild it with `memforecast grids build tiny-old --force`"):
        registry.resolve_grid("tiny-old")
    assert main(["grids", "list"]) == 0
    out = capsys.readouterr().out
    assert f"build revision {BUILD_REVISION - 1}" in out and "memforecast grids build tiny-old --force" in out


def test_identical_grids_under_two_names_give_identical_rows(tiny_cache, catalog, tmp_path, capsys):
    registry.register("tiny-copy", tiny_cache["config"], "the same grid under another name")
    shutil.copyfile(tiny_cache["path"], registry.get("tiny-copy").path)
    assert forecast(catalog, tmp_path / "sys", "--grid", "tiny", "--grid", "tiny-copy") == 0
    text = capsys.readouterr().out
    assert "the same universes" in text and "not from Monte Carlo noise" in text
    frame = pd.read_csv(tmp_path / "sys" / "systematics.csv")
    single = pd.read_csv(tiny_cache["root"] / "first" / "forecast.csv")
    assert len(frame) == len(single) == 1
    for stem, key in (("detected", "n_detected_median"), ("mem_gt_3", "n_snr_mem_gt_3_median"),
                      ("mem_gt_5", "n_snr_mem_gt_5_median"), ("n_det", "bf_events_median"),
                      ("p_max_gt_20", "p_max_snr_mem_gt_20")):
        assert frame[f"{stem}[tiny]"].equals(frame[f"{stem}[tiny-copy]"])
        assert frame[f"{stem}[tiny]"].iloc[0] == pytest.approx(single[key].iloc[0])  # same draws as one forecast
        ratio = frame[f"{stem}[tiny-copy]/[tiny]"].iloc[0]
        assert ratio == 1.0 or (pd.isna(ratio) and frame[f"{stem}[tiny]"].iloc[0] in (0.0, float("inf")))
    assert frame["detected[tiny]"].iloc[0] > 0
    record = json.load(open(tmp_path / "sys" / "systematics.json"))
    assert [g["name"] for g in record["grids"]] == ["tiny", "tiny-copy"]
    assert record["grids"][0]["data_checksum"] == record["grids"][1]["data_checksum"]
    for name in ("systematics.md", "systematics.tex", "systematics.txt"):
        assert "shared" in open(tmp_path / "sys" / name).read() or "same universes" in open(
            tmp_path / "sys" / name).read()
    assert any(p.startswith("systematics_p_max_") and p.endswith(".png") for p in os.listdir(tmp_path / "sys"))


def test_grids_with_other_q_axes_say_what_each_could_not_place(tiny_cache, catalog, tmp_path, capsys):
    """A grid with a shorter q axis keeps fewer events; the summary and systematics.json count, per grid,
    the events outside its axes, and the difference is exactly the first grid's events above the cut."""
    from memforecast.commands import run_systematics
    from memforecast.population.systematics import differing_events, outside_grid

    narrow = tmp_path / "narrow.toml"
    narrow.write_text(TINY.replace("q = [1.0, 4.0]", "q = [1.0, 2.0]"))
    registry.register("tiny-narrow-q", str(narrow), "tiny with q <= 2")
    assert forecast(catalog, tmp_path / "sys", "--grid", "tiny", "--grid", "tiny-narrow-q", "--build-missing") == 0
    text = capsys.readouterr().out
    record = json.load(open(tmp_path / "sys" / "systematics.json"))
    counts = record["outside_grid"]
    wide, cut = counts["tiny"]["heavy-delays-sn"], counts["tiny-narrow-q"]["heavy-delays-sn"]
    srun = run_systematics(["tiny", "tiny-narrow-q"], catalog=catalog, years=(2,), universes=40, orderings=20).run
    kept = srun.first.results[0].population
    above = int((kept.q > 2.0).sum())
    assert above > 0
    assert cut["outside_grid"] - wide["outside_grid"] == above  # those, and only those, no longer placed
    assert cut.get("outside_grid_mass", 0) == wide.get("outside_grid_mass", 0)  # the same mass axis
    # q is read before the spins: the q count grows by those and by the events above the cut already out in spin
    assert cut.get("outside_grid_q", 0) - wide.get("outside_grid_q", 0) >= above
    assert outside_grid(srun) == counts
    assert differing_events(srun) == {"tiny-narrow-q": ["heavy-delays-sn"]}
    assert "Events each grid could not place" in text
    assert f"tiny-narrow-q: heavy-delays-sn {cut['outside_grid']} (" in text
    assert "keeps other events of heavy-delays-sn" in text and "Monte Carlo noise" in text
    assert "Events each grid could not place" in open(tmp_path / "sys" / "systematics.txt").read()


def test_corrupt_cached_grid_is_refused_and_rebuilt_only_on_request(tiny_cache, catalog, tmp_path, capsys):
    registry.register("tiny-bad", tiny_cache["config"], "a damaged copy")
    target = registry.get("tiny-bad").path
    import pyarrow.parquet as pq

    from memforecast.grid import schema

    columns, _, _ = schema.read_grid(tiny_cache["path"])
    columns["gram_ae"][2, 3] *= 1.001  # one damaged value; the stored metadata (and checksum) kept
    table = schema.to_arrow(columns).replace_schema_metadata(pq.read_schema(tiny_cache["path"]).metadata)
    pq.write_table(table, target)
    data = open(target, "rb").read()
    for extra in ((), ("--build-missing",)):
        assert forecast(catalog, tmp_path / "out", "--grid", "tiny-bad", *extra) == 2
        err = capsys.readouterr().err
        assert "memforecast grids build tiny-bad --force" in err and len(err.strip().splitlines()) == 1
        assert "fails its data checksum" in err
        assert open(target, "rb").read() == data  # refused, not rebuilt behind the user's back
    assert main(["grids", "list"]) == 0
    listing = capsys.readouterr().out
    assert "tiny-bad" in listing and "tiny " in listing
    from memforecast.commands import list_grids

    grids = list_grids()
    assert grids.text() + "\n" == listing  # the API's listing is the command's, line for line
    table = grids.table.set_index("name")
    assert table.loc["tiny-bad", "state"] == "damaged" and "--force" in table.loc["tiny-bad", "fix"]
    assert table.loc["tiny", "state"] == "built" and table.loc["tiny", "accuracy"] == "accuracy not measured"
    assert table.loc["tiny", "size_mb"] == os.path.getsize(tiny_cache["path"]) / 1e6
    assert table.loc["galactic-4yr", "state"] == "missing" and pd.isna(table.loc["galactic-4yr", "size_mb"])


@pytest.mark.slow
def test_damaged_grid_is_rebuilt_by_grids_build_to_the_same_checksum(tiny_cache, capsys):
    registry.register("tiny-rebuilt", tiny_cache["config"], "rebuilt")
    target = registry.get("tiny-rebuilt").path
    open(target, "wb").write(b"not a parquet file")
    assert main(["grids", "build", "tiny-rebuilt", "--workers", "1"]) == 0
    record = json.load(open(registry.get("tiny-rebuilt").build_record_path))
    assert record["data_checksum"] == json.loads(tiny_cache["first"][1])["data_checksum"]
    assert main(["grids", "build", "tiny-rebuilt"]) == 0
    assert "already built" in capsys.readouterr().out


def test_report_systematics_section_names_every_grid(tiny_cache, catalog, tmp_path):
    registry.register("tiny-two", tiny_cache["config"], "the same grid again")
    shutil.copyfile(tiny_cache["path"], registry.get("tiny-two").path)
    out = tmp_path / "report"
    assert main(["report", "--catalog", catalog, "--grid", "tiny", "--universes", "20", "--years", "2",
                 "--points", "5", "4", "--no-noise-study", "--out", str(out),
                 "--systematics", "tiny", "tiny-two", "--systematics-model", "heavy-delays-sn"]) == 0
    index = open(out / "index.md").read()
    section = index[index.index("## Systematics"):]
    assert "not from Monte Carlo noise" in section
    assert "systematics_p_max_heavy-delays-sn.png" in section and (out / "systematics"
                                                                   / "systematics_p_max_heavy-delays-sn.png").exists()
    checksum = json.loads(tiny_cache["first"][1])["data_checksum"]
    assert section.count(checksum) == 2 and "**tiny-two**" in section


def test_the_not_built_message_scales_the_build_time_with_the_configuration(tmp_path, monkeypatch):
    """A larger configuration (wide-q: 14 q nodes instead of 10) is announced as a longer build."""
    monkeypatch.setenv(registry.CACHE_ENV, str(tmp_path))
    assert registry.build_minutes() == "4-5 min"
    assert registry.build_minutes(2 * 840) == "8-10 min"
    with pytest.raises(registry.GridNotBuiltError, match=r"about 6-7 min on 2 cores"):
        registry.resolve_grid("wide-q")
    with pytest.raises(registry.GridNotBuiltError, match=r"about 4-5 min on 2 cores"):
        registry.resolve_grid("mrdv1")
