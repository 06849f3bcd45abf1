"""The registry of catalogue formats: a format of one's own is read end to end like the built-in ones, an ending
belongs to one format, and a file no format claims gets the message it always got."""

import json
import os
import pickle

import numpy as np
import pytest

from memforecast import errors
from memforecast.errors import CatalogueError, InputError
from memforecast.population.catalogs import (catalogue_formats, load_models, parse_column_map, read_catalogue,
                                             read_model, register_format, select_columns, unregister_format)
from memforecast.population.catalogs import readers, registry
from memforecast.runtime.executors import ProcessExecutor

#: z, m1, m2, chi1z, chi2z of one year: a swapped pair (row 1), a negative redshift (row 2), a spin above 1 (row 4).
EVENTS = np.array([[1.0, 2e6, 1e6, 0.1, -0.2],
                   [2.5, 3e5, 9e5, 0.5, 0.3],
                   [-1.0, 1e6, 1e6, 0.0, 0.0],
                   [7.0, 4e6, 2e5, -0.9, 0.2],
                   [3.0, 1e6, 5e5, 1.5, 0.0]])
NAMES = ("z", "m1", "m2", "chi1z", "chi2z")


@pytest.fixture(autouse=True)
def own_registry(monkeypatch):
    """Each test registers into a copy of the registry, so that none leaks into another."""
    monkeypatch.setattr(registry, "_FORMATS", dict(registry._FORMATS))


def read_evj(path, columns):
    """A format of one's own: a JSON object of columns (``.evj``), renamed by the column map."""
    with open(path, encoding="utf-8") as handle:
        try:
            table = json.load(handle)
        except ValueError as error:
            raise CatalogueError(f"{path}: not a JSON object of columns ({error})") from None
    raw = select_columns({name: np.asarray(values, dtype=float) for name, values in table.items()}, columns, path)
    return raw, {"written_by": "evj"}, None


def write_evj(path, events, names=NAMES):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as handle:
        json.dump({name: events[:, i].tolist() for i, name in enumerate(names)}, handle)
    return str(path)


def write_text(path, events, names=NAMES):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(" ".join(names) + "\n")
        handle.writelines(" ".join(repr(float(v)) for v in row) + "\n" for row in events)
    return str(path)


def same_years(a, b):
    assert [os.path.basename(c.path).split(".")[0] for c in a.years] == [
        os.path.basename(c.path).split(".")[0] for c in b.years]
    for x, y in zip(a.years, b.years):
        assert (x.n_read, x.dropped, x.swapped) == (y.n_read, y.dropped, y.swapped)
        for name in NAMES:
            np.testing.assert_array_equal(getattr(x, name), getattr(y, name))


def test_a_registered_format_is_read_end_to_end_as_the_same_events_in_text(tmp_path):
    register_format("evj", ".evj", read_evj)
    for k in range(3):
        shifted = EVENTS * [1 + 0.1 * k, 1, 1, 1, 1]
        write_evj(tmp_path / "json-model" / f"year_{k}.evj", shifted)
        write_text(tmp_path / "text-model" / f"year_{k}.txt", shifted)
    (tmp_path / "json-model" / "README.md").write_text("three years")
    models = load_models(str(tmp_path))
    assert [m.name for m in models] == ["json-model", "text-model"]
    own, text = models
    same_years(own, text)
    assert own.dropped() == {"non_positive_redshift": 3, "spin_above_1": 3} and own.n_swapped == 3
    assert own.skipped == {"README.md": "documentation"}
    assert own.years[0].meta == {"written_by": "evj"} and text.years[0].meta == {}
    # read in forked processes too, with the same catalogues
    same_years(read_model(str(tmp_path / "json-model"), executor=ProcessExecutor(2)), own)


class UnregisteringExecutor:
    """Runs each job as a process that never registered ``evj`` would: pickled, then run with ``evj`` gone."""

    def map(self, fn, items, on_result=None, while_waiting=None):
        jobs = [pickle.dumps((fn, item)) for item in items]
        unregister_format("evj")
        return [job(item) for job, item in map(pickle.loads, jobs)]


def test_each_file_goes_to_the_executor_with_its_format(tmp_path):
    register_format("evj", ".evj", read_evj)
    for k in range(2):
        write_evj(tmp_path / f"year_{k}.evj", EVENTS)
    here = read_model(str(tmp_path))
    same_years(read_model(str(tmp_path), executor=UnregisteringExecutor()), here)
    assert registry.catalogue_format("year_0.evj") is None


def test_a_registered_format_takes_the_column_map_strict_mode_and_an_explicit_format(tmp_path):
    register_format("evj", [".EVJ", ".evj.json"], read_evj)
    path = write_evj(tmp_path / "m" / "year_0.evj.json", EVENTS, names=("Redshift", "M1", "M2", "S1", "S2"))
    columns = parse_column_map("z=Redshift,m1=M1,m2=M2,chi1z=S1,chi2z=S2")
    renamed = read_catalogue(path, columns=columns)
    text = read_catalogue(write_text(tmp_path / "year_0.txt", EVENTS))
    assert (renamed.n_read, renamed.dropped, renamed.swapped) == (text.n_read, text.dropped, text.swapped)
    np.testing.assert_array_equal(renamed.m1, text.m1)
    with pytest.raises(CatalogueError, match=r"year_0.evj.json: row 2 \(0-based\) fails the check "
                                             r"'non_positive_redshift'"):
        read_catalogue(path, columns=columns, strict=True)
    with pytest.raises(CatalogueError, match=r"missing column\(s\) \['z', 'm1', 'm2'\]; the file has "
                                             r"\['Redshift', 'M1', 'M2', 'S1', 'S2'\] .*rename columns with a column map"):
        read_catalogue(path)
    odd = tmp_path / "events.json"
    odd.write_text((tmp_path / "m" / "year_0.evj.json").read_text())
    assert read_catalogue(str(odd), columns=columns, format="evj").n_read == len(EVENTS)
    with pytest.raises(InputError, match=r"`format`: no catalogue format 'json'; registered: parquet, hdf5, text, evj"):
        read_catalogue(str(odd), format="json")
    assert registry.catalogue_format("YEAR_1.EVJ") == "evj"


def test_an_ending_belongs_to_one_format_unless_replaced(tmp_path):
    with pytest.raises(InputError, match=r"`endings`: '\.txt' is read by the catalogue format 'text' already; choose "
                                         r"another ending, or pass `replace=True` to read it as 'mine'"):
        register_format("mine", [".mine", ".TXT"], read_evj)
    with pytest.raises(InputError, match=r"'\.dat\.gz' is read by the catalogue format 'text' already"):
        register_format("mine", ".dat.gz", read_evj)
    with pytest.raises(InputError, match=r"a catalogue format 'hdf5' is registered already \(endings \.h5, \.hdf5\)"):
        register_format("hdf5", ".hdf", read_evj)
    with pytest.raises(InputError, match=r"`endings`: '\.gz' is a compression, not a format"):
        register_format("mine", ".gz", read_evj)
    with pytest.raises(InputError, match=r"`endings`: 'csv' is not a file-name ending"):
        register_format("mine", "csv", read_evj)
    with pytest.raises(InputError, match=r"`reader` must be a function"):
        register_format("mine", ".mine", "read_evj")
    assert [f.name for f in catalogue_formats()] == ["parquet", "hdf5", "text"]  # nothing refused was registered

    path = write_evj(tmp_path / "year_0.csv", EVENTS)
    with pytest.raises(CatalogueError, match="the file has no header line"):  # text reads the JSON as one line
        read_catalogue(path)
    register_format("mine", ".csv", read_evj, replace=True)
    assert read_catalogue(path).meta == {"written_by": "evj"}
    assert ".csv" not in registry.format_for("y.txt").endings
    assert registry.catalogue_format("year_0.csv.gz") is None  # the compressed ending went with it
    assert "*.csv" in registry.accepted_endings()
    unregister_format("mine")
    assert registry.catalogue_format(path) is None
    with pytest.raises(InputError, match=r"`name`: no catalogue format 'mine'"):
        unregister_format("mine")


def test_a_file_no_format_claims_gets_todays_message(tmp_path):
    (tmp_path / "y.fits").write_bytes(b"SIMPLE")
    accepted = ("*.parquet, *.pq, *.h5, *.hdf5, *.txt, *.dat, *.cat, *.csv, *.tsv, and the text endings compressed "
                "(.gz, .bz2, .xz)")
    with pytest.raises(CatalogueError) as caught:
        read_catalogue(str(tmp_path / "y.fits"))
    assert str(caught.value) == f"{tmp_path / 'y.fits'}: not a catalogue file name; accepted: {accepted}"
    write_text(tmp_path / "year_0.txt", EVENTS)
    with pytest.raises(CatalogueError) as caught:
        read_model(str(tmp_path))
    assert str(caught.value) == f"{tmp_path}: y.fits is not a catalogue file (accepted: {accepted}); remove or rename it"
    register_format("fits", ".fits", read_evj)
    assert "*.fits" in registry.accepted_endings()
    with pytest.raises(CatalogueError, match=r"y.fits: not a JSON object of columns"):
        read_model(str(tmp_path))


def test_a_reader_that_breaks_the_contract_is_a_bug_with_a_traceback(tmp_path):
    register_format("bad", ".bad", lambda path, columns: {"z": [1.0]})
    (tmp_path / "y.bad").write_text("")
    with pytest.raises(TypeError, match=r"the reader of catalogue format 'bad' returned dict, not \(raw, meta, lines\)"):
        read_catalogue(str(tmp_path / "y.bad"))


def test_catalogue_error_lives_in_errors_and_the_old_names_still_import():
    assert readers.CatalogueError is errors.CatalogueError and issubclass(CatalogueError, InputError)
    old = ("ANGLE_SLACK AZIMUTH_COLUMNS CATALOGUE_META_KEY COMMENT_PREFIXES COMPRESSIONS Catalogue CatalogueError "
           "DOCUMENTATION_PREFIXES DOCUMENTATION_SUFFIXES DROP_REASONS EVENT_COLUMNS HDF5_SUFFIXES InputError "
           "KNOWN_COLUMNS LOG10_MASS_LIMIT MASS_FRAMES MissingDependencyError ModelList OPTION_KEYS PANDAS_TABLE_FIX "
           "PARQUET_COLUMNS PARQUET_SUFFIXES PopulationModel READ_THREADS REDSHIFT_LIMIT RawColumns "
           "SKIPPED_DOCUMENTATION SKIPPED_HIDDEN SPIN_COLUMNS TEXT_SUFFIXES UNIT_OPTIONS accepted_endings "
           "aligned_spins catalog_layout catalogue_files catalogue_format check_units describe_skipped file_checksum "
           "is_documentation mass_frame parse_column_map read_catalogue read_hdf5_columns read_model "
           "read_parquet_columns read_text_columns unit_options validate_events").split()
    assert [name for name in old if not hasattr(readers, name)] == []
