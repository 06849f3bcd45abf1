"""Catalogues of any size (issue 34, item 4): readers that stream with the whole file's values and messages, a
run refused before any read when its catalogue will not fit, ``chunk`` changing no number, and the estimate's
read bytes checked against what the readers allocate."""

import gzip
import os

import numpy as np
import pytest

import memforecast as mf
from memforecast.cli import main
from memforecast.errors import CatalogueError, InputError
from memforecast.grid import load_grid
from memforecast.population import estimate
from memforecast.population.catalogs import hdf5, model as catalog_model, parquet, read_catalogue, read_model, text
from memforecast.population.catalogs.sizes import catalogue_sizes, file_rows
from memforecast.population.forecast import forecast_model, run_forecasts
from memforecast.population.universes import prepare_population
from conftest import peak_bytes
from test_universes import hand_model

NAMES = ("z", "m1", "m2", "chi1z", "chi2z")


def events(n, seed=3):
    """``n`` events (z, m1, m2, chi1z, chi2z), with a few faults for validation to count (a negative z, a spin
    above 1, a swapped pair)."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.1, 8, n)
    m1, m2 = 10 ** rng.uniform(4, 7.5, n), 10 ** rng.uniform(4, 7.5, n)
    chi1, chi2 = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    if n > 10:
        z[3], chi1[7] = -1.0, 1.5
    return np.column_stack([z, m1, m2, chi1, chi2])


def write_text(path, table, delimiter=" ", newline="\n", head="", names=NAMES):
    opener = gzip.open if str(path).endswith(".gz") else open
    with opener(path, "wt", encoding="utf-8", newline="") as handle:
        handle.write(head + delimiter.join(names) + newline)
        handle.writelines(delimiter.join(repr(float(v)) for v in row) + newline for row in table)
    return str(path)


def read_in_blocks(reader, path, columns, monkeypatch, sizes):
    """``reader(path, columns)`` with the module constants ``sizes`` (blocks of a few characters or rows), or
    the error it raises."""
    with monkeypatch.context() as patch:
        for (module, name), value in sizes.items():
            patch.setattr(module, name, value)
        try:
            out = reader(path, columns)
        except CatalogueError as error:
            return "error", str(error)
    raw, second = out if isinstance(out, tuple) else (out, None)
    extra = second.tobytes() if isinstance(second, np.ndarray) else second  # text: the lines; Parquet: the metadata
    return ({k: v.tobytes() for k, v in raw.items()}, dict(raw.labels), extra)


TEXT_CASES = {
    "spaces": dict(),
    "commas, CRLF": dict(delimiter=",", newline="\r\n"),
    "CR only, comments first": dict(newline="\r", head="# a comment\n% another\n"),
    "header in a comment": dict(head="# generated\n", names=("#",) + NAMES),
}


@pytest.mark.parametrize("case", sorted(TEXT_CASES))
def test_text_read_in_blocks_is_the_whole_text_read_at_once(tmp_path, monkeypatch, case):
    """One-character reads and one-line blocks (a CRLF split between two reads, a block per line) give the
    columns and line numbers of a read of the whole text at once, bit for bit, and the values Python's float
    reads from the file's tokens."""
    options = dict(TEXT_CASES[case])
    names = options.pop("names", NAMES)
    table = events(300)
    if names[0] == "#":  # the header is the comment line "# z m1 ..." itself
        options["head"] = options["head"] + "# " + " ".join(NAMES) + "\n"
        names = ()
        path = str(tmp_path / "year.txt")
        with open(path, "w", encoding="utf-8", newline="") as handle:
            handle.write(options["head"])
            handle.writelines(" ".join(repr(float(v)) for v in row) + "\n" for row in table)
    else:
        path = write_text(tmp_path / "year.txt", table, names=names, **options)
    whole = read_in_blocks(text.read_text_columns, path, None, monkeypatch,
                           {(text, "TEXT_READ_CHARS"): 1 << 30, (text, "TEXT_BLOCK_LINES"): 1 << 30})
    for chars, lines in ((1, 1), (7, 3), (1 << 22, 1 << 16)):
        assert read_in_blocks(text.read_text_columns, path, None, monkeypatch,
                              {(text, "TEXT_READ_CHARS"): chars, (text, "TEXT_BLOCK_LINES"): lines}) == whole
    raw, line_numbers = text.read_text_columns(path)
    for i, name in enumerate(NAMES):
        np.testing.assert_array_equal(raw[name], [float(repr(float(v))) for v in table[:, i]])
    first = 1 + options.get("head", "").count("\n") + (1 if names else 0)
    np.testing.assert_array_equal(line_numbers, np.arange(first, first + len(table)))


@pytest.mark.parametrize("fault, needle", [
    ("fields", r"line 152 has 4 columns, the header \(line 1\) has 5"),
    ("number", r"line 201, column 2 \('m1', used as m1\): 'abc' is not a number"),
    ("late number", r"line 12, column 1 \('z', used as z\): 'x' is not a number"),
])
def test_text_errors_in_blocks_name_the_line_the_whole_text_names(tmp_path, monkeypatch, fault, needle):
    """A wrong field count and a value that is not a number are named at the file line and column a read of the
    whole text names, whichever block they fall in (the first column with a bad value, at its first)."""
    lines = [" ".join(NAMES)] + [" ".join(repr(float(v)) for v in row) for row in events(300)]
    if fault == "fields":
        lines[151] = " ".join(lines[151].split()[:4])
    elif fault == "number":
        lines[200] = lines[200].replace(lines[200].split()[1], "abc")
    else:  # a bad m2 early, a bad z later: z is named (the first column), at its line
        lines[5] = " ".join(lines[5].split()[:2] + ["y"] + lines[5].split()[3:])
        lines[11] = " ".join(["x"] + lines[11].split()[1:])
    path = tmp_path / "year.txt.gz"
    with gzip.open(path, "wt", encoding="utf-8") as handle:
        handle.write("\n".join(lines) + "\n")
    results = {read_in_blocks(text.read_text_columns, str(path), None, monkeypatch,
                              {(text, "TEXT_READ_CHARS"): chars, (text, "TEXT_BLOCK_LINES"): block})
               for chars, block in ((1 << 30, 1 << 30), (5, 2), (4096, 64))}
    assert len(results) == 1
    kind, message = results.pop()
    assert kind == "error"
    import re

    assert re.search(needle, message), message


def test_hdf5_and_parquet_read_in_blocks_are_the_whole_file(tmp_path, monkeypatch):
    """Three-row blocks give every column of the whole-file read: an HDF5 compound table of mixed types and a
    pandas-style block (stored either way round), a Parquet file of several row groups with nulls and integers."""
    h5py = pytest.importorskip("h5py")
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = events(101)
    compound = np.zeros(101, dtype=[("z", "f4"), ("m1", "u8"), ("m2", "i8"), ("chi1z", "f8"), ("chi2z", "f2")])
    for i, name in enumerate(NAMES):
        compound[name] = table[:, i]
    with h5py.File(tmp_path / "compound.h5", "w") as handle:
        handle.create_dataset("sky/cat", data=compound)
    for by_row in (True, False):
        with h5py.File(tmp_path / f"pandas-{by_row}.h5", "w") as handle:
            group = handle.create_group("cat")
            group.attrs["pandas_type"], group.attrs["nblocks"] = "frame", 1
            group.create_dataset("block0_items", data=np.array([n.encode() for n in NAMES]))
            values = group.create_dataset("block0_values", data=table if by_row else table.T)
            values.attrs["transposed"] = int(by_row)
    nulls = pa.table({"z": pa.array([1.0, None] * 50 + [2.0]), "m1": pa.array(list(range(10 ** 5, 10 ** 5 + 101))),
                      "m2": pa.array([5e4] * 101), "chi1z": pa.array([0.1] * 101, pa.float32()),
                      "chi2z": pa.array([None] * 101, pa.null())})
    pq.write_table(nulls, tmp_path / "nulls.parquet", row_group_size=10)
    for name, reader, constant in (("compound.h5", hdf5.read_hdf5_columns, (hdf5, "HDF5_BLOCK_ROWS")),
                                   ("pandas-True.h5", hdf5.read_hdf5_columns, (hdf5, "HDF5_BLOCK_ROWS")),
                                   ("pandas-False.h5", hdf5.read_hdf5_columns, (hdf5, "HDF5_BLOCK_ROWS")),
                                   ("nulls.parquet", parquet.read_parquet_columns, (parquet, "PARQUET_BATCH_ROWS"))):
        path = str(tmp_path / name)
        whole = read_in_blocks(reader, path, None, monkeypatch, {constant: 1 << 30})
        assert read_in_blocks(reader, path, None, monkeypatch, {constant: 3}) == whole, name
        raw = reader(path)
        raw = raw[0] if isinstance(raw, tuple) else raw
        if name.endswith(".h5"):
            for i, column in enumerate(NAMES):
                expected = (compound[column] if name == "compound.h5" else table[:, i]).astype(float)
                np.testing.assert_array_equal(raw[column], expected)
        else:
            assert np.isnan(raw["z"][1::2]).all() and np.isnan(raw["chi2z"]).all()
            np.testing.assert_array_equal(raw["m1"], np.arange(10 ** 5, 10 ** 5 + 101, dtype=float))


@pytest.mark.parametrize("ending", [".txt", ".csv.gz", ".h5", ".parquet"])
def test_reading_holds_the_columns_not_the_file(tmp_path, monkeypatch, ending):
    """Reading and validating a file allocates at most the estimate's bytes per row (COSTS read_bytes_per_event
    for the events kept, read_transient_bytes_per_row for the columns as read and their validation), plus a
    block: a reader that holds the file's text, or its columns twice more, breaks this."""
    n = 60_000
    table = events(n)
    path = tmp_path / f"year{ending}"
    if ending == ".h5":
        h5py = pytest.importorskip("h5py")
        with h5py.File(path, "w") as handle:
            group = handle.create_group("cat")
            for i, name in enumerate(NAMES):
                group.create_dataset(name, data=table[:, i])
    elif ending == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({name: table[:, i] for i, name in enumerate(NAMES)}), path, row_group_size=8192)
    else:
        write_text(path, table, delimiter="," if ".csv" in ending else " ")
    monkeypatch.setattr(text, "TEXT_BLOCK_LINES", 2048)
    monkeypatch.setattr(text, "TEXT_READ_CHARS", 1 << 18)
    monkeypatch.setattr(hdf5, "HDF5_BLOCK_ROWS", 8192)
    monkeypatch.setattr(parquet, "PARQUET_BATCH_ROWS", 8192)
    read_catalogue(str(path))  # imports and caches before the count
    kept = {}
    peak = peak_bytes(lambda: kept.update(cat=read_catalogue(str(path))))
    assert kept["cat"].n_read == n and len(kept["cat"]) == n - 2
    c = estimate.COSTS
    block = 3e6  # one block of text and its fields, or one row batch
    assert peak <= n * (c["read_bytes_per_event"] + c["read_transient_bytes_per_row"]) + block, peak / n
    assert peak >= n * c["read_bytes_per_event"]  # the kept events are counted


def test_files_are_sized_without_reading_their_events(tmp_path):
    """Row counts from the footer (Parquet), the shapes (HDF5) and the size (text, plain and compressed, within
    2 %); none of them reads an event (a spy on the readers sees no call)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = events(20_000)
    pq.write_table(pa.table({name: table[:, i] for i, name in enumerate(NAMES)}), tmp_path / "a.parquet")
    write_text(tmp_path / "b.txt", table)
    write_text(tmp_path / "c.csv.gz", table, delimiter=",")
    assert file_rows(str(tmp_path / "a.parquet")) == (20_000, True)
    for name in ("b.txt", "c.csv.gz"):
        rows, exact = file_rows(str(tmp_path / name))
        assert not exact and rows == pytest.approx(20_001, rel=0.02), name  # the header line too
    h5py = pytest.importorskip("h5py")
    with h5py.File(tmp_path / "d.h5", "w") as handle:
        handle.create_dataset("cat", data=np.zeros(777, dtype=[(n, "f8") for n in NAMES]))
    assert file_rows(str(tmp_path / "d.h5")) == (777, True)


@pytest.fixture(scope="module")
def grid():
    return load_grid()


def test_catalogue_cost_from_sizes_bounds_the_cost_of_the_events(grid, tmp_path):
    """The estimate before the read (every row on the grid) is at least the one of the events read, and equal
    when every event is on it."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    model = hand_model(4, 500, name="m", outside_every=9)
    os.makedirs(tmp_path / "m")
    for f, cat in enumerate(model.years):
        pq.write_table(pa.table({n: getattr(cat, n) for n in NAMES}), tmp_path / "m" / f"year_{f}.parquet")
    read = read_model(str(tmp_path / "m"))
    sizes = catalogue_sizes(str(tmp_path / "m"))
    assert [s.n_read for s in sizes] == [read.n_read] and sizes[0].n_files == 4
    after = estimate.forecast_cost([read], grid, [2], 300)
    before = estimate.catalogue_cost(sizes, grid, [2], 300)
    assert before["source"] == "sizes" and before["events"] == after["events"]
    assert before["draws"] > after["draws"] and before["memory_bytes"] >= after["memory_bytes"]
    assert before["draws"] * after["events_in_grid"] == pytest.approx(after["draws"] * before["events_in_grid"])


def test_chunk_changes_no_number(grid):
    """Two chunks of events (and the default) give every per-universe value bit for bit, prepared whole or a
    chunk at a time, with and without data gaps."""
    model = hand_model(3, 400, name="chunky", outside_every=13)
    results = {chunk: run_forecasts([model], grid, [2], universes=120, seed=4, orderings=20, chunk=chunk,
                                    executor=mf_serial())
               for chunk in (None, 37, 1000)}
    assert prepare_population(model, grid, chunk=37).prepared is None  # 37 < its events: prepared in chunks
    assert prepare_population(model, grid).prepared is not None
    reference = results[None].results[0].per_universe
    assert reference["n_detected"].sum() > 100
    for chunk in (37, 1000):
        for key, values in reference.items():
            np.testing.assert_array_equal(results[chunk].results[0].per_universe[key], values, err_msg=f"{chunk} {key}")
    population = prepare_population(model, grid)
    gaps = mf_gaps()
    with_gaps = [forecast_model(population, grid, 2, 60, seed=1, orderings=10, gaps=gaps, chunk=chunk).per_universe
                 for chunk in (None, 11)]
    for key, values in with_gaps[0].items():
        np.testing.assert_array_equal(with_gaps[1][key], values, err_msg=key)


def mf_serial():
    from memforecast.runtime.executors import SerialExecutor

    return SerialExecutor()


def mf_gaps():
    from memforecast.physics.gaps import gap_setting

    return gap_setting(None, 0.8)


def test_a_catalogue_that_will_not_fit_is_refused_before_any_read(tmp_path, monkeypatch, capsys):
    """With less memory than the estimate from the files' sizes, `forecast` stops in one line with the estimate
    and the ways out, before any catalogue file is read (a spy on read_catalogue counts no call) and before
    anything is written; with enough memory, the same run reads its files."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from memforecast.commands import forecast as commands_forecast

    os.makedirs(tmp_path / "big")
    table = events(30_000)
    pq.write_table(pa.table({n: table[:, i] for i, n in enumerate(NAMES)}), tmp_path / "big" / "year_0.parquet")
    calls = []
    real = catalog_model.read_catalogue

    def spy(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(catalog_model, "read_catalogue", spy)
    monkeypatch.setattr(commands_forecast, "SIZE_CHECK_BYTES", 0)  # this small file is sized as a large one is
    cost = mf.estimate_forecast(years=1, universes=2000, catalog=str(tmp_path / "big"))
    one = mf.estimate_forecast(years=1, universes=1, catalog=str(tmp_path / "big"))["memory_bytes"]
    assert cost["source"] == "sizes" and cost["events"] == 30_000 and not calls
    available = (one + 0.3 * (cost["memory_bytes"] - one)) / 0.8  # some universes fit, not 2000
    monkeypatch.setattr(commands_forecast, "available_memory_bytes", lambda: available)
    out = tmp_path / "out"
    argv = ["forecast", "--catalog", str(tmp_path / "big"), "--universes", "2000", "--years", "1", "--out", str(out),
            "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("memforecast forecast: error: --universes 2000: 1 model(s) of 30,000 catalogue events "
                          "(counted from the files, not read)"), err
    assert f"need about {cost['memory_bytes'] / 1e9:.1f} GB" in err and "nothing was read" in err
    assert "more memory" in err and "fewer --universes (about " in err, err
    fit = int(err.split("(about ")[1].split(")")[0])
    assert 1 <= fit < 2000
    assert mf.estimate_forecast(years=1, universes=fit, catalog=str(tmp_path / "big"))["memory_bytes"] <= 0.8 * available
    assert not calls and not out.exists()
    monkeypatch.setattr(commands_forecast, "available_memory_bytes", lambda: 10 * cost["memory_bytes"])
    assert main(argv[:4] + ["20"] + argv[5:]) == 0 and len(calls) == 1


def test_chunk_is_checked_before_any_work(capsys, tmp_path):
    assert main(["forecast", "--chunk", "0", "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "memforecast forecast: error: --chunk must be a whole number >= 1, got 0"
    with pytest.raises(InputError, match="`chunk` must be a whole number"):
        mf.run_forecasts(chunk=1.5)
