"""What a catalogue directory holds is all accounted for, values in a wrong unit are refused or converted on
request, and input mistakes get messages that name the real problem and its fix."""

import math
import os

import numpy as np
import pytest
from conftest import needs

from memforecast.population.catalogs import (CatalogueError, load_models, parse_column_map, read_catalogue,
                                             read_model)
from memforecast.population.catalogs.readers import LOG10_MASS_LIMIT, REDSHIFT_LIMIT
from memforecast.errors import InputError
from memforecast.physics.params import distance_from_redshift

HEADER = "z m1 m2 a1 a2 thS1 thS2 phS1 phS2\n"


def year(path, rows, header=HEADER, prefix=""):
    """A text catalogue: ``header`` (after ``prefix``, e.g. '% '), then one row per event."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as handle:
        handle.write(prefix + header)
        for row in rows:
            handle.write(" ".join(repr(float(v)) for v in row) + "\n")
    return str(path)


def events(n=40, seed=3):
    """``n`` MBHB events in radians and Msun: z, m1, m2, a1, a2, thS1, thS2, phS1, phS2."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.5, 12, n), 10 ** rng.uniform(5, 7, n), 10 ** rng.uniform(4, 5, n),
                            rng.uniform(0, 0.99, n), rng.uniform(0, 0.99, n), np.arccos(rng.uniform(-1, 1, n)),
                            np.arccos(rng.uniform(-1, 1, n)), rng.uniform(0, 2 * np.pi, n),
                            rng.uniform(0, 2 * np.pi, n)])


# --- every path under --catalog: read, a model, or named with its reason -------------------------------

def test_a_sub_directory_of_a_model_is_refused_with_its_name_and_the_fix(tmp_path):
    model = tmp_path / "model"
    year(model / "year_0.txt", events(3))
    year(model / "extra" / "year_4.csv", events(3))
    with pytest.raises(CatalogueError, match=r"model: sub-directory extra/ would not be read: a model is one "
                                             r"directory of 1-year files.*move the files up.*beside it"):
        read_model(str(model))
    with pytest.raises(CatalogueError, match="sub-directory extra/"):
        load_models(str(model))              # --catalog on the model itself
    with pytest.raises(CatalogueError, match="sub-directory extra/"):
        load_models(str(tmp_path))           # --catalog on its parent: the nested directory is not passed over
    os.rename(model / "extra", model / ".extra")  # hidden: named, not read
    loaded = read_model(str(model))
    assert loaded.n_files == 1 and list(loaded.skipped) == [".extra/"] and "hidden" in loaded.skipped[".extra/"]


def test_every_entry_of_a_catalogue_root_is_a_model_or_named_with_its_reason(tmp_path):
    year(tmp_path / "model-a" / "year_0.txt", events(3))
    (tmp_path / "model-a" / ".DS_Store").write_bytes(b"\0\0\0\1Bud1")
    (tmp_path / "model-a" / ".ipynb_checkpoints").mkdir()
    (tmp_path / "model-a" / "NOTES.md").write_text("how it was made")
    year(tmp_path / "group" / "model-b" / "year_0.txt", events(3))   # a model one level too deep
    (tmp_path / "empty").mkdir()
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "README.md").write_text("about the models")
    (tmp_path / "README.md").write_text("the catalogue root")
    (tmp_path / ".DS_Store").write_bytes(b"\0")
    models = load_models(str(tmp_path))
    assert [m.name for m in models] == ["model-a"]
    assert models[0].skipped == {".DS_Store": "hidden: its name starts with '.' or '__'",
                                 ".ipynb_checkpoints/": "hidden: its name starts with '.' or '__'",
                                 "NOTES.md": "documentation"}
    skipped = models.skipped
    assert sorted(skipped) == [".DS_Store", "README.md", "docs/", "empty/", "group/"]
    assert skipped["empty/"] == "empty" and skipped["docs/"] == "no catalogue files, only README.md"
    assert f"give --catalog {tmp_path / 'group'}" in skipped["group/"]
    assert [m.name for m in load_models(str(tmp_path / "group"))] == ["model-b"]  # the fix it names works
    # the whole picture: every entry is one of the models' files or named
    named = {os.path.join(str(tmp_path), n.rstrip("/")) for n in skipped}
    named |= {os.path.join(models[0].directory, n.rstrip("/")) for n in models[0].skipped}
    read = {c.path for c in models[0].years} | {models[0].directory}
    for directory, subdirectories, files in os.walk(tmp_path):
        for name in subdirectories + files:
            path = os.path.join(directory, name)
            assert path in read or path in named or any(path.startswith(n + os.sep) for n in named), path


def test_a_catalogue_file_given_as_the_directory_says_so_and_names_its_directory(tmp_path):
    path = year(tmp_path / "model" / "year_0.txt", events(3))
    for call in (load_models, read_model):
        with pytest.raises(CatalogueError, match=rf"year_0.txt: is a file; a model is a directory of 1-year files.*"
                                                 rf"name its directory instead, e.g. `catalog={tmp_path / 'model'}`$"):
            call(path)
    with pytest.raises(CatalogueError, match="no such catalogue directory"):
        load_models(str(tmp_path / "missing"))


# --- units: refused with the likely unit, converted only when asked --------------------------------------

def test_spin_angles_in_degrees_are_refused_naming_the_column_and_converted_on_request(tmp_path):
    rows = events()
    radians = read_catalogue(year(tmp_path / "rad" / "y.txt", rows))
    degrees = rows.copy()
    degrees[:, 5:] = np.rad2deg(degrees[:, 5:])
    path = year(tmp_path / "deg" / "y.txt", degrees)
    first = int(np.flatnonzero(degrees[:, 5] > math.pi)[0])
    with pytest.raises(CatalogueError, match=rf"y.txt: column 'thS1' is a spin polar angle .* in \[0, 3.142\] rad, "
                                             rf"but \d+ of 40 values \(the first at line {first + 2}: .*\) are outside "
                                             r"it; they look like degrees: add angles=deg to `columns`"):
        read_catalogue(path)
    converted = read_catalogue(path, columns=parse_column_map("angles=deg"))
    np.testing.assert_allclose(converted.chi1z, radians.chi1z, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(converted.chi2z, radians.chi2z, rtol=1e-12, atol=1e-15)
    # nearly aligned spins in degrees (every thS below 3 deg) pass the polar check: the azimuths give them away
    aligned = degrees.copy()
    aligned[:, 5:7] = np.linspace(0.0, 3.0, len(aligned))[:, None]
    with pytest.raises(CatalogueError, match=r"column 'phS1' is a spin azimuth.*they look like degrees"):
        read_catalogue(year(tmp_path / "aligned" / "y.txt", aligned))
    # an angle that is neither: refused, and angles=deg does not hide it; renamed columns are named as the file has them
    wild = rows.copy()
    wild[4, 6] = 400.0
    path = year(tmp_path / "wild" / "y.txt", wild, header="z m1 m2 a1 a2 thS1 Theta2 phS1 phS2\n")
    with pytest.raises(CatalogueError, match=r"column 'Theta2' \(used as thS2\).*line 6: 400\) are outside it; "
                                             "neither radians nor degrees"):
        read_catalogue(path, columns={"thS2": "Theta2"})
    with pytest.raises(CatalogueError, match=r"in \[0, 180\] deg \(angles=deg\).*400\) are outside it; fix"):
        read_catalogue(path, columns={"thS2": "Theta2", "angles": "deg"})
    # the edges are angles: 0, a rounded pi, and azimuths in [-pi, pi]
    edges = rows[:3].copy()
    edges[:, 5], edges[:, 6], edges[:, 7] = [0.0, 3.1416, math.pi], [math.pi, 0.0, 1.0], [-math.pi, 0.0, 2 * math.pi]
    assert len(read_catalogue(year(tmp_path / "edges" / "y.txt", edges))) == 3


def test_log10_masses_are_refused_and_converted_on_request_and_light_seeds_are_accepted(tmp_path):
    rows = events()
    msun = read_catalogue(year(tmp_path / "msun" / "y.txt", rows))
    logs = rows.copy()
    logs[:, 1:3] = np.log10(logs[:, 1:3])
    path = year(tmp_path / "log" / "y.txt", logs)
    with pytest.raises(CatalogueError, match=rf"every mass in column 'm1' and column 'm2' is below "
                                             rf"{LOG10_MASS_LIMIT:g} Msun .*look like log10\(m / Msun\).*add "
                                             "masses=log10 to `columns`.*or masses=msun"):
        read_catalogue(path)
    converted = read_catalogue(path, columns=parse_column_map("masses=log10"))
    np.testing.assert_allclose(converted.m1, msun.m1, rtol=1e-12)
    np.testing.assert_allclose(converted.m2, msun.m2, rtol=1e-12)
    with pytest.raises(CatalogueError, match=r"\(masses=log10\), but 40 of 40 values .* are 20 or more"):
        read_catalogue(year(tmp_path / "msun" / "y.txt", rows), columns={"masses": "log10"})
    # light seeds: remnants of tens to thousands of Msun, a file with its heaviest at 25 Msun, are solar masses
    light = rows.copy()
    light[:, 1], light[:, 2] = np.geomspace(25.0, 5e3, len(light)), np.geomspace(5.0, 2e3, len(light))
    assert len(read_catalogue(year(tmp_path / "light" / "y.txt", light))) == len(light)
    light[:, 1:3] = np.minimum(light[:, 1:3], 19.0)   # every mass below 20 Msun: named, and accepted when said
    path = year(tmp_path / "light" / "y.txt", light)
    with pytest.raises(CatalogueError, match="masses=msun"):
        read_catalogue(path)
    assert read_catalogue(path, columns={"masses": "msun"}).m1.max() == 19.0


def test_distances_in_the_redshift_column_are_refused_and_converted_on_request(tmp_path):
    rows = events()
    redshifts = read_catalogue(year(tmp_path / "z" / "y.txt", rows))
    for unit, scale in (("Mpc", 1.0), ("Gpc", 1e-3)):
        distances = rows.copy()
        distances[:, 0] = distance_from_redshift(rows[:, 0]) * scale
        path = year(tmp_path / unit / "y.txt", distances, header=HEADER.replace("z ", "DL ", 1))
        columns = {"z": "DL"}
        if unit == "Mpc":
            with pytest.raises(CatalogueError, match=rf"column 'DL' \(used as z\) is the redshift, but 40 of 40 values"
                                                     rf" .* are above {REDSHIFT_LIMIT:g}.*luminosity distances; add "
                                                     r"redshift=Mpc \(or redshift=Gpc\)"):
                read_catalogue(path, columns=columns)
        converted = read_catalogue(path, columns={**columns, "redshift": unit})
        np.testing.assert_allclose(converted.z, redshifts.z, rtol=2e-3)
    assert parse_column_map("redshift=mpc,angles=DEG") == {"redshift": "Mpc", "angles": "deg"}
    with pytest.raises(CatalogueError, match="angles is one of rad, deg"):
        parse_column_map("angles=grad")
    # redshift=z keeps a value above the limit; NaN and z <= 0 are still dropped and counted, not converted
    odd = rows[:4].copy()
    odd[:, 0] = [150.0, np.nan, -1.0, 2.0]
    cat = read_catalogue(year(tmp_path / "odd" / "y.txt", odd), columns={"redshift": "z"})
    assert cat.z.tolist() == [150.0, 2.0] and cat.dropped == {"non_finite": 1, "non_positive_redshift": 1}


def test_the_shipped_presets_pass_the_unit_checks_unchanged():
    """Every shipped preset file reads to its own columns, bit for bit: no event dropped, swapped,
    converted or refused (the rows and values are read again here with pyarrow, not by the reader)."""
    import pyarrow.parquet as pq

    from memforecast.population.catalogs import PRESETS

    models = load_models()
    assert sorted(m.name for m in models) == sorted(PRESETS)
    for model in models:
        assert model.synthetic and model.n_files >= 10 and model.n_read > 0
        assert not model.dropped() and model.n_swapped == 0
        for cat in model.years:  # a year of a low-rate preset may hold no event
            table = pq.read_table(cat.path)
            assert cat.n_read == len(cat) == table.num_rows, cat.path
            for name in ("z", "m1", "m2", "chi1z", "chi2z"):
                assert np.array_equal(getattr(cat, name), table.column(name).to_numpy()), (cat.path, name)


# --- messages that point the right way ------------------------------------------------------------------

def test_strict_names_the_first_faulty_line_whichever_check_it_fails(tmp_path):
    path = tmp_path / "y.dat"
    path.write_text("# z m1 m2 chi1z chi2z\n1 2e5 1e5 0.1 0.2\n1 2e5 1e5 1.5 0.2\n2 -3e5 1e5 0.1 0.2\n"
                    "3 2e5 1e5 0.1 2.0\n")
    assert read_catalogue(str(path)).dropped == {"non_positive_mass": 1, "spin_above_1": 2}
    with pytest.raises(CatalogueError, match=r"y.dat: line 3 fails the check 'spin_above_1' \(.*\); it is the first "
                                             r"of 3 faulty events \(non_positive_mass 1, spin_above_1 2\)"):
        read_catalogue(str(path), strict=True)
    path.write_text("# z m1 m2 chi1z chi2z\n1 -2e5 1e5 1.5 0.2\n1 nan 1e5 0.1 0.2\n")
    with pytest.raises(CatalogueError, match=r"line 2 fails the checks 'non_positive_mass', 'spin_above_1'"):
        read_catalogue(str(path), strict=True)


@pytest.mark.parametrize("layout", ["header", "comments"])
def test_a_percent_header_is_read_like_a_hash_header(tmp_path, layout):
    rows = events(5)
    plain = read_catalogue(year(tmp_path / "hash" / "y.dat", rows, prefix="# "))
    text = "% " + HEADER if layout == "header" else "% made by model.f90, year 3\n% " + HEADER
    path = tmp_path / "pct" / "y.dat"
    year(path, rows, header=text)
    with open(path, "a") as handle:
        handle.write("% end of year 3\n")
    cat = read_catalogue(str(path))
    assert cat.n_read == 5 and np.array_equal(cat.m1, plain.m1) and np.array_equal(cat.chi2z, plain.chi2z)


def _pandas_fixed(path, frame_columns, n):
    """The layout pandas' ``DataFrame.to_hdf(path, key="cat")`` writes (PyTables 'fixed' format), with h5py: one
    float block and one string block, the float block stored transposed (rows x columns)."""
    import h5py

    floats = [name for name, values in frame_columns.items() if values.dtype.kind == "f"]
    with h5py.File(path, "w") as handle:
        group = handle.create_group("cat")
        group.attrs.update({"pandas_type": np.bytes_(b"frame"), "nblocks": np.int64(2), "ndim": np.int64(2)})
        group.create_dataset("axis0", data=np.array([n.encode() for n in frame_columns]))
        group.create_dataset("axis1", data=np.arange(n))
        group.create_dataset("block0_items", data=np.array([n.encode() for n in floats]))
        values = group.create_dataset("block0_values", data=np.column_stack([frame_columns[n] for n in floats]))
        values.attrs["transposed"] = np.uint8(1)
        group.create_dataset("block1_items", data=np.array([b"label"]))
        group.create_dataset("block1_values", data=["a pickled list of strings"], dtype=h5py.string_dtype())


@needs("h5py")
def test_pandas_hdf5_fixed_frames_are_read_and_table_blocks_get_the_fix(tmp_path):
    import h5py

    rows = events(6)
    frame = {"z": rows[:, 0], "m1": rows[:, 1], "m2": rows[:, 2], "chi1z": rows[:, 3] * np.cos(rows[:, 5]),
             "chi2z": rows[:, 4] * np.cos(rows[:, 6]), "label": np.array([b"Q3"] * 6)}
    _pandas_fixed(tmp_path / "fixed.h5", frame, 6)
    cat = read_catalogue(str(tmp_path / "fixed.h5"))
    swap = rows[:, 1] < rows[:, 2]
    np.testing.assert_array_equal(cat.m1, np.where(swap, rows[:, 2], rows[:, 1]))
    np.testing.assert_array_equal(cat.chi2z, np.where(swap, frame["chi1z"], frame["chi2z"]))
    with pytest.raises(CatalogueError, match=r"column 'label' \(used as z\) has type object"):
        read_catalogue(str(tmp_path / "fixed.h5"), columns={"z": "label"})
    # 'table' format without data_columns: the names are pickled in PyTables attributes
    table = np.zeros(6, dtype=[("index", "<i8"), ("values_block_0", "<f8", (5,)), ("values_block_1", "S2", (1,))])
    table["values_block_0"] = np.column_stack([frame[n] for n in ("z", "m1", "m2", "chi1z", "chi2z")])
    with h5py.File(tmp_path / "table.h5", "w") as handle:
        group = handle.create_group("cat")
        group.attrs["pandas_type"] = np.bytes_(b"frame_table")
        group.create_dataset("table", data=table)
    with pytest.raises(CatalogueError, match=r"table.h5: no column names: the table has \['index', 'values_block_0', "
                                             r"'values_block_1'\]; it was written by pandas \(DataFrame.to_hdf, "
                                             r"PyTables 'table' format\).*data_columns=True.*df.to_parquet"):
        read_catalogue(str(tmp_path / "table.h5"))


@needs("tables", "pandas")
def test_files_pandas_writes_with_pytables(tmp_path):
    import pandas as pd

    rows = events(6)
    frame = pd.DataFrame({"z": rows[:, 0], "m1": rows[:, 1], "m2": rows[:, 2], "chi1z": 0.1, "chi2z": -0.2,
                          "n": np.arange(6), "label": ["Q3"] * 6})
    expected = np.maximum(rows[:, 1], rows[:, 2])
    frame.to_hdf(tmp_path / "fixed.h5", key="cat")
    frame.to_hdf(tmp_path / "columns.h5", key="cat", format="table", data_columns=True)
    for name in ("fixed.h5", "columns.h5"):
        np.testing.assert_array_equal(read_catalogue(str(tmp_path / name)).m1, expected)
    frame.to_hdf(tmp_path / "table.h5", key="cat", format="table")
    with pytest.raises(CatalogueError, match="written by pandas"):
        read_catalogue(str(tmp_path / "table.h5"))


# --- the Python API's bad input is an InputError ----------------------------------------------------------

def test_api_errors_on_bad_input_are_input_errors(monkeypatch):
    from memforecast.grid import threads
    from memforecast.population.maps import plane, waterfall
    from memforecast.runtime.resources import shipped_path
    from memforecast.population.universes import draw_file_sets

    with pytest.raises(InputError, match="`y_axis='mass'`"):
        plane("mass", 10, 10, {})
    with pytest.raises(InputError, match="give a grid, or direct=True"):
        waterfall("q")
    with pytest.raises(InputError, match="needs 5 distinct 1-year files; the model has only 3"):
        draw_file_sets(np.random.default_rng(0), 3, 5, 2)
    with pytest.raises(InputError, match="not a shipped data directory"):
        shipped_path("nothing")
    with pytest.raises(InputError, match=r"`threads` must be a whole number >= 1, got 'two'"):
        threads.set_threads("two")
    monkeypatch.setenv("MEMFORECAST_THREADS", "many")
    with pytest.raises(InputError, match="MEMFORECAST_THREADS='many' is not a whole number"):
        threads._default_threads()


# --- the command line: the summary and forecast.json name what was not read; grids list verifies ----------

SHIPPED = os.path.join(os.path.dirname(__file__), "..", "grids", "default.parquet")
shipped_grid = pytest.mark.skipif(not os.path.isfile(SHIPPED), reason="no shipped grid in this checkout")


@shipped_grid
def test_forecast_names_every_entry_it_did_not_read_in_its_summary_and_record(tmp_path, capsys):
    import json

    from memforecast.cli import main

    root = tmp_path / "models"
    for k in range(2):
        year(root / "model-a" / f"year_{k}.txt", events(30, seed=k))
    (root / "model-a" / ".DS_Store").write_bytes(b"\0")
    (root / "model-a" / "README.md").write_text("model a")
    (root / "nested" / "model-b").mkdir(parents=True)
    out = tmp_path / "out"
    args = ["forecast", "--catalog", str(root), "--years", "1", "--universes", "3", "--no-progress", "--out", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert f"{root}: not read: nested/ (no files, only directories" in text
    assert "model-a: 60 events in 2 files" in text and "not read: .DS_Store (hidden" in text and "README.md (documentation)" in text
    record = json.load(open(out / "forecast.json"))
    assert list(record["options"]["catalog_not_read"]) == ["nested/"]
    assert record["models"]["model-a"]["not_read"] == {".DS_Store": "hidden: its name starts with '.' or '__'",
                                                       "README.md": "documentation"}
    year(root / "model-a" / "extra" / "year_9.txt", events(3))
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "sub-directory extra/ would not be read" in err
    assert main(args[:2] + [str(root / "model-a" / "year_0.txt")] + args[3:]) == 2
    err = capsys.readouterr().err.strip()
    assert "is a file; a model is a directory of 1-year files" in err and f"--catalog {root / 'model-a'}" in err


@shipped_grid
def test_grids_list_calls_a_cached_grid_with_flipped_bytes_damaged(tmp_path, monkeypatch, capsys):
    import json
    import shutil

    from memforecast.cli import main
    from memforecast.grid import registry

    monkeypatch.setenv(registry.CACHE_ENV, str(tmp_path / "cache"))
    config = os.path.join(os.path.dirname(SHIPPED), "default.toml")
    registry.register("copy", config, "the shipped grid under another name")
    path = registry.get("copy").path
    os.makedirs(os.path.dirname(path))
    shutil.copyfile(SHIPPED, path)

    def listing():
        assert main(["grids", "list"]) == 0
        return {line.split()[0]: line for line in capsys.readouterr().out.splitlines() if line[:1].strip()}

    assert listing()["copy"].split()[1] == "built"
    data = bytearray(open(path, "rb").read())
    footer = int.from_bytes(data[-8:-4], "little")
    at = 4 + (len(data) - footer - 12) // 3           # inside the column data, away from the footer
    data[at:at + 8] = bytes(b ^ 0xFF for b in data[at:at + 8])
    open(path, "wb").write(bytes(data))
    assert registry.status(registry.get("copy"))["state"] == "built"  # the stored metadata alone cannot tell
    rows = listing()
    assert rows["copy"].split()[1] == "damaged" and rows["default"].split()[1] == "built"
    assert main(["grids", "list"]) == 0
    assert "fails its data checksum: rebuild it: memforecast grids build copy --force" in capsys.readouterr().out
    verified = json.load(open(tmp_path / "cache" / "grids" / "verified.json"))
    stat = os.stat(path)
    assert verified[os.path.abspath(path)] == {"size": stat.st_size, "mtime_ns": stat.st_mtime_ns, "ok": False,
                                               "error": verified[os.path.abspath(path)]["error"]}
    shutil.copyfile(SHIPPED, path)                    # a new version of the file is checked again
    assert listing()["copy"].split()[1] == "built"
