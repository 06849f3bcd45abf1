"""Readers of 1-year MBHB catalogue files, with validation that counts what it changes.

A population model is a directory of 1-year files (docs/design.md §2.13).  Formats, by file-name ending:

* **Parquet** (``.parquet``, ``.pq``; our schema, :data:`PARQUET_COLUMNS`): ``z``,
  source-frame ``m1``, ``m2`` [Msun], aligned spins ``chi1z``, ``chi2z``; generator
  metadata under :data:`CATALOGUE_META_KEY`.  Each column used is checked by type
  (integer or floating point) before it is read.
* **Text with a named header** (``.txt``, ``.dat``, ``.cat``, ``.csv``, ``.tsv``), the LDC /
  Barausse et al. (2020) style read by ``np.genfromtxt(..., names=True)``: a line of column
  names, then one event per line, separated by whitespace or by commas.  The header is the
  first line, with or without a leading ``#``; further ``#`` lines are comments.  Any
  mix of numeric and non-numeric columns: only the columns used are parsed.  A file with
  only its header is a year with no mergers.
* **HDF5** (``.h5``, ``.hdf5``; needs h5py): one table, a compound dataset (the LDC's
  catalogue layout) or a group of 1-D column datasets; ``table=PATH`` in the column map
  chooses among several.
* **Headerless text** with a column-index map, e.g.
  ``{"z": 0, "m1": 1, "m2": 2, "a1": 3, "a2": 4, "thS1": 5, "thS2": 6}``.

Text files may be compressed (``.gz``, ``.bz2``, ``.xz``, e.g. ``year_3.dat.gz``); they are
read transparently.  A column map (:func:`parse_column_map`, ``--columns``) gives column
indices, renames header columns (``z=Redshift,m1=M1``) and may declare the masses
detector-frame (``frame=detector``: ``m = m_det / (1 + z)``, for the ``Redshifted...``
mass columns of public LISA MBHB releases).

Spins may be given as ``chi1z`` / ``chi2z``, as ``a1 a2 thS1 thS2`` (magnitude and polar
angle [rad], ``chi_z = a cos thS``), or as vectors ``chi1x chi1y chi1z`` (flattened to z,
paper Sec. V; the vector's norm is checked).

Validation (:func:`validate_events`), per event, never silently:

=============================  =========================================================
fault                          action
=============================  =========================================================
missing column                 :class:`CatalogueError` naming the column and the file
a used value is not a number   :class:`CatalogueError` naming file, line and column
NaN / inf in a used column     dropped, counted as ``non_finite``
``m1 <= 0`` or ``m2 <= 0``     dropped, counted as ``non_positive_mass``
``z <= 0``                     dropped, counted as ``non_positive_redshift``
spin magnitude > 1             dropped, counted as ``spin_above_1``
``m1 < m2``                    masses and spins swapped, counted as ``swapped``
=============================  =========================================================

With ``strict=True`` every fault except the swap raises :class:`CatalogueError` instead,
naming the file's line number (text) or the table row (Parquet).  Every file in a model
directory is read, or named in an error; only documentation files (``README*``, ``*.md``,
``*.rst``) are passed over, and they are listed in :attr:`PopulationModel.skipped`.
"""

from __future__ import annotations

import bz2
import csv
import gzip
import hashlib
import json
import lzma
import os
from dataclasses import dataclass, field

import numpy as np

from memforecast.errors import InputError, MissingDependencyError
from memforecast.params import in_range

#: Columns of our Parquet catalogue schema (source-frame masses in Msun).
PARQUET_COLUMNS = ("z", "m1", "m2", "chi1z", "chi2z")
#: Parquet schema-metadata key holding the generator's JSON record.
CATALOGUE_META_KEY = b"memforecast.catalogue"
#: File name endings read as catalogue files in a model directory.
PARQUET_SUFFIXES = (".parquet", ".pq")
TEXT_SUFFIXES = (".txt", ".dat", ".cat", ".csv", ".tsv")
HDF5_SUFFIXES = (".h5", ".hdf5")
#: Compressions of text files read transparently (file-name ending -> opener).
COMPRESSIONS = {".gz": gzip.open, ".bz2": bz2.open, ".xz": lzma.open}
#: Files in a model directory that are documentation, not catalogues (passed over, and listed).
DOCUMENTATION_PREFIXES = ("readme", "license", "changelog")
DOCUMENTATION_SUFFIXES = (".md", ".rst")
#: Reasons an event is dropped by :func:`validate_events`, in the order they are checked.
DROP_REASONS = ("non_finite", "non_positive_mass", "non_positive_redshift", "spin_above_1")
#: Column names a catalogue (or a column map) can give: redshift, component masses, spins.
EVENT_COLUMNS = ("z", "m1", "m2")
SPIN_COLUMNS = ("chi1x", "chi1y", "chi1z", "chi2x", "chi2y", "chi2z", "a1", "a2", "thS1", "thS2")
KNOWN_COLUMNS = EVENT_COLUMNS + SPIN_COLUMNS
#: Frames the component masses of a file can be in (the column map's ``frame=`` entry).
MASS_FRAMES = ("source", "detector")


def accepted_endings():
    """The accepted file-name endings, for messages."""
    text = ", ".join(f"*{t}" for t in TEXT_SUFFIXES)
    return (f"{', '.join('*' + p for p in PARQUET_SUFFIXES + HDF5_SUFFIXES)}, {text}, and the text endings "
            f"compressed ({', '.join(COMPRESSIONS)})")


class CatalogueError(InputError):
    """A catalogue file or directory that cannot be read as asked."""


@dataclass
class Catalogue:
    """The validated events of one 1-year catalogue file.

    Attributes
    ----------
    path : str
    z, m1, m2, chi1z, chi2z : ndarray
        Redshift, source-frame component masses [Msun] with ``m1 >= m2``, aligned spins.
    n_read : int
        Rows in the file.
    dropped : dict
        ``{reason: count}`` of rows dropped by validation (:data:`DROP_REASONS`).
    swapped : int
        Rows whose ``m1 < m2`` were swapped (with their spins).
    meta : dict
        Generator metadata (Parquet files written by :mod:`memforecast.catalogs.synthetic`).
    checksum : str
        SHA-256 of the file's bytes.
    """

    path: str
    z: np.ndarray
    m1: np.ndarray
    m2: np.ndarray
    chi1z: np.ndarray
    chi2z: np.ndarray
    n_read: int
    dropped: dict = field(default_factory=dict)
    swapped: int = 0
    meta: dict = field(default_factory=dict)
    checksum: str = ""

    def __len__(self):
        return int(self.z.size)


@dataclass
class PopulationModel:
    """A population model: a named directory of 1-year catalogues.

    Attributes
    ----------
    name : str
    directory : str
    years : list of Catalogue
        One per file, in file-name order.
    synthetic : bool
        True for the embedded synthetic presets (labelled so in every output).
    meta : dict
        The preset's generator metadata (empty for user catalogues).
    skipped : list of str
        Documentation files of the directory that were not read (README, ``*.md``).
    """

    name: str
    directory: str
    years: list
    synthetic: bool = False
    meta: dict = field(default_factory=dict)
    skipped: list = field(default_factory=list)

    @property
    def n_files(self):
        return len(self.years)

    @property
    def label(self):
        """Name as shown in tables and figures (synthetic presets say so)."""
        return f"{self.name} (synthetic)" if self.synthetic else self.name

    def dropped(self):
        """``{reason: count}`` of validation drops summed over the files."""
        total = {}
        for cat in self.years:
            for reason, count in cat.dropped.items():
                total[reason] = total.get(reason, 0) + count
        return total

    @property
    def n_read(self):
        return sum(cat.n_read for cat in self.years)

    @property
    def n_swapped(self):
        return sum(cat.swapped for cat in self.years)


def file_checksum(path):
    """SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def parse_column_map(text):
    """Parse a column map: ``"z=0,m1=1,m2=2"`` -> ``{"z": 0, "m1": 1, "m2": 2}``.

    Values are column indices (0-based) or header names (``z=Redshift,m1=M1``); the entry
    ``frame=detector`` (or ``frame=source``, the default) says which frame the masses are in.

    Raises
    ------
    CatalogueError
        For an entry that is not ``NAME=VALUE``, a name that is not a catalogue column, or a frame
        that is neither ``source`` nor ``detector``.
    """
    mapping = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        if "=" not in item:
            raise CatalogueError(f"column map entry {item!r} is not NAME=INDEX or NAME=HEADER_NAME "
                                 "(e.g. 'z=0,m1=1,m2=2,a1=3,...' or 'z=Redshift,frame=detector')")
        name, value = (s.strip() for s in item.split("=", 1))
        if name == "frame":
            if value not in MASS_FRAMES:
                raise CatalogueError(f"column map entry frame={value!r}: the masses' frame is 'source' or 'detector'")
            mapping[name] = value
            continue
        if name == "table":
            mapping[name] = value
            continue
        if name not in KNOWN_COLUMNS:
            raise CatalogueError(f"column map entry {item!r}: {name!r} is not a catalogue column; "
                                 f"use {', '.join(KNOWN_COLUMNS)}, frame or table")
        mapping[name] = int(value) if value.lstrip("-").isdigit() else value
    return mapping


def mass_frame(columns):
    """The frame of the masses a column map declares (``"source"`` without one)."""
    return (columns or {}).get("frame", "source")


def _is_number(token):
    try:
        float(token)
    except ValueError:
        return False
    return True


def _looks_like_header(tokens):
    """A line of column names: mostly not numbers (a data row may hold a few string labels)."""
    return bool(tokens) and sum(_is_number(t) for t in tokens) < 0.5 * len(tokens)


def catalogue_format(path):
    """``"parquet"``, ``"hdf5"``, ``"text"`` or ``None`` (not a catalogue file) from a file name's ending."""
    name = os.path.basename(path).lower()
    compressed = name.endswith(tuple(COMPRESSIONS))
    if compressed:
        name = name[: name.rindex(".")]
    if name.endswith(PARQUET_SUFFIXES):
        return None if compressed else "parquet"
    if name.endswith(HDF5_SUFFIXES):
        return None if compressed else "hdf5"
    if name.endswith(TEXT_SUFFIXES):
        return "text"
    return None


def is_documentation(name):
    """True for files of a model directory that document it (README, LICENSE, *.md, *.rst)."""
    lower = name.lower()
    return lower.startswith(DOCUMENTATION_PREFIXES) or lower.endswith(DOCUMENTATION_SUFFIXES)


def _column_sources(header, n_fields, columns, path):
    """Where each known column is: ``{name: (field index, label)}``.

    Header names that are known columns come first; the column map then adds or overrides
    (by index, or by a header name).
    """
    sources = {}
    if header is not None:
        for i, name in enumerate(header):
            if name in KNOWN_COLUMNS and name not in sources:
                sources[name] = (i, name)
    for name, source in (columns or {}).items():
        if name in ("frame", "table"):
            continue
        if name not in KNOWN_COLUMNS:
            raise CatalogueError(f"{path}: column map names {name!r}, not a catalogue column "
                                 f"({', '.join(KNOWN_COLUMNS)})")
        if isinstance(source, int):
            if n_fields is not None and not -n_fields <= source < n_fields:
                raise CatalogueError(f"{path}: column map puts {name!r} at index {source}, the file has "
                                     f"{n_fields} columns")
            index = source % n_fields if n_fields else source
            sources[name] = (index, header[index] if header is not None else f"index {index}")
        elif header is None:
            raise CatalogueError(f"{path}: headerless file, column map value {source!r} for {name!r} must be "
                                 "an index")
        elif source in header:
            sources[name] = (header.index(source), source)
        else:
            raise CatalogueError(f"{path}: column map names {source!r} for {name!r}, the header has {list(header)}")
    return sources


def _used_columns(sources, path, available):
    """The columns the forecast needs, from those a file has: z, m1, m2 and one spin set per hole."""
    missing = [name for name in EVENT_COLUMNS if name not in sources]
    if missing:
        raise CatalogueError(f"{path}: missing column(s) {missing}; the file has {available} "
                             "(need z, source-frame m1 m2 [Msun] and spins; rename columns with a column map, "
                             "e.g. --columns z=Redshift,m1=Mass1,m2=Mass2)")
    used = list(EVENT_COLUMNS)
    for k in ("1", "2"):
        for choice in ((f"chi{k}x", f"chi{k}y", f"chi{k}z"), (f"chi{k}z",), (f"a{k}", f"thS{k}")):
            if all(name in sources for name in choice):
                used += choice
                break
        else:
            raise CatalogueError(
                f"{path}: no spin columns for black hole {k}: need chi{k}z, or a{k} and thS{k} "
                f"(chi = a cos thS), or chi{k}x chi{k}y chi{k}z; the file has {available}")
    return used


def _open_text(path):
    """A text handle on a catalogue file, decompressing ``.gz``, ``.bz2``, ``.xz``."""
    opener = next((func for suffix, func in COMPRESSIONS.items() if path.lower().endswith(suffix)), open)
    return opener(path, "rt", encoding="utf-8-sig", newline="")  # -sig: a leading byte-order mark is no name


def _read_lines(path):
    try:
        with _open_text(path) as handle:
            return handle.read().splitlines()
    except UnicodeDecodeError as error:
        raise CatalogueError(f"{path}: not a UTF-8 text file ({error}); text catalogues are tables of numbers "
                             "with a header line") from None
    except (OSError, EOFError, lzma.LZMAError) as error:
        raise CatalogueError(f"{path}: cannot be read or decompressed ({error})") from None


def _splitter(delimiter):
    if delimiter == ",":
        return lambda line: [t.strip() for t in next(csv.reader([line]))]
    return str.split


def read_text_columns(path, columns=None):
    """The used columns of a text catalogue, as floats, with the file line of each event.

    Parameters
    ----------
    path : str
        A text file, plain or compressed (see :data:`COMPRESSIONS`).
    columns : dict, optional
        Column map (:func:`parse_column_map`): ``{name: index}`` for a headerless file,
        ``{name: header_name}`` to rename header columns.  Without it the first line must be a
        header of names.

    Returns
    -------
    raw : dict of ndarray
        ``z``, ``m1``, ``m2`` and the spin columns used (see :func:`aligned_spins`).
    lines : ndarray of int
        The 1-based line number of each event in the file.

    Raises
    ------
    CatalogueError
        Naming the file, the line and the column: no header and no column map, a line with a
        different number of fields than the header, a used value that is not a number.
    """
    lines = _read_lines(path)
    numbered = [(i, line.strip()) for i, line in enumerate(lines, start=1) if line.strip()]
    comments = []
    while numbered and numbered[0][1].startswith("#"):
        comments.append(numbered.pop(0))
    # comma-separated if the first line that is not a comment has a comma (else whitespace)
    split = _splitter("," if numbered and "," in numbered[0][1] else None)
    header, header_line = None, None
    if numbered and _looks_like_header(split(numbered[0][1])):
        header_line, text = numbered.pop(0)
        header = split(text)
    elif comments:
        # the comment line that names the columns: as wide as the data, and naming the most known columns
        n_data = len(split(numbered[0][1])) if numbered else None
        names = set(KNOWN_COLUMNS) | {v for v in (columns or {}).values() if isinstance(v, str)}
        best = -1
        for line_no, text in comments:
            text = text.lstrip("#").strip()
            line_split = split if numbered else _splitter("," if "," in text else None)
            tokens = line_split(text)
            score = sum(t in names for t in tokens)
            if (n_data is None or len(tokens) == n_data) and _looks_like_header(tokens) and score > best:
                header_line, header, best = line_no, tokens, score
    if header is None and not columns:
        if not numbered:
            raise CatalogueError(f"{path}: the file is empty; a year without mergers keeps its header line")
        raise CatalogueError(f"{path}: the file has no header line; give a column-index map "
                             "(e.g. --columns z=0,m1=1,m2=2,a1=3,a2=4,thS1=5,thS2=6)")
    rows = [(line_no, text) for line_no, text in numbered if not text.startswith("#")]
    n_fields = len(header) if header is not None else (len(split(rows[0][1])) if rows else None)
    sources = _column_sources(header, n_fields, columns, path)
    available = list(header) if header is not None else f"{n_fields} unnamed columns"
    used = _used_columns(sources, path, available)
    indices = [sources[name][0] for name in used]
    values = [[] for _ in used]
    line_numbers = np.empty(len(rows), dtype=np.int64)
    where = f"the header (line {header_line})" if header is not None else f"line {rows[0][0] if rows else 0}"
    for r, (line_no, text) in enumerate(rows):
        fields = split(text)
        if len(fields) != n_fields:
            raise CatalogueError(f"{path}: line {line_no} has {len(fields)} columns, {where} has {n_fields}")
        for column, index in zip(values, indices):
            column.append(fields[index])
        line_numbers[r] = line_no
    raw = {}
    for name, column in zip(used, values):
        try:
            raw[name] = np.array(column, dtype=float)
        except ValueError:
            r = next(i for i, token in enumerate(column) if not _is_number(token))
            index, label = sources[name]
            raise CatalogueError(f"{path}: line {line_numbers[r]}, column {index + 1} ({label!r}, used as {name}): "
                                 f"{column[r]!r} is not a number") from None
    return raw, line_numbers


def _generator_metadata(path, text):
    """The generator record of a Parquet catalogue (a JSON object; its ``preset``, if any, an object too)."""
    key = CATALOGUE_META_KEY.decode()
    try:
        meta = json.loads(text)
    except ValueError as error:
        raise CatalogueError(f"{path}: schema metadata {key!r} is not JSON ({error}); remove it or write the "
                             "generator record as a JSON object") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("preset", {}), dict):
        raise CatalogueError(f"{path}: schema metadata {key!r} must be a JSON object whose 'preset' (if any) is an "
                             "object; remove the key for a catalogue of your own")
    return meta


def read_parquet_columns(path, columns=None):
    """The used columns and the generator metadata of a Parquet catalogue.

    Each used column is checked by type before it is read: integer or floating point (nulls
    become NaN and are counted by validation); strings, lists, timestamps and the like are refused.

    Parameters
    ----------
    path : str
    columns : dict, optional
        Column map renaming the file's columns (:func:`parse_column_map`).

    Returns
    -------
    raw : dict of ndarray
    meta : dict
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        # one file, opened once (read_table would set up pyarrow.dataset for it)
        parquet_file = pq.ParquetFile(path)
        schema = parquet_file.schema_arrow
    except Exception as error:  # pyarrow raises several types for damaged files
        raise CatalogueError(f"{path}: not a readable Parquet file ({error})") from None
    names = list(schema.names)
    sources = _column_sources(names, len(names), columns, path)
    used = _used_columns(sources, path, names)
    for name in used:
        index, label = sources[name]
        kind = schema.field(index).type
        if not (pa.types.is_integer(kind) or pa.types.is_floating(kind) or pa.types.is_null(kind)):
            raise CatalogueError(f"{path}: column {label!r} (used as {name}) has type {kind}, not numbers; "
                                 "store one integer or floating-point value per event (vector spins as "
                                 "chi1x chi1y chi1z)")
    try:
        table = parquet_file.read(columns=sorted({sources[name][1] for name in used}))
    except Exception as error:
        raise CatalogueError(f"{path}: not a readable Parquet file ({error})") from None
    meta = {}
    schema_meta = schema.metadata or {}
    if CATALOGUE_META_KEY in schema_meta:
        meta = _generator_metadata(path, schema_meta[CATALOGUE_META_KEY])
    raw = {}
    for name in used:
        column = table.column(sources[name][1])
        raw[name] = (np.full(len(column), np.nan) if pa.types.is_null(column.type)
                     else column.to_numpy(zero_copy_only=False).astype(float))
    return raw, meta


def _hdf5_tables(handle, h5py):
    """The tables of an HDF5 file: compound datasets, and groups of equal-length 1-D datasets (one per column)."""
    found = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and obj.dtype.names:
            found["/" + name] = {field: obj.fields(field)[()] for field in obj.dtype.names}
        elif isinstance(obj, h5py.Group):
            children = {key: item for key, item in obj.items() if isinstance(item, h5py.Dataset) and item.ndim == 1
                        and not item.dtype.names}
            if len(children) >= 3 and len({item.shape[0] for item in children.values()}) == 1:
                found["/" + name if name else "/"] = {key: item[()] for key, item in children.items()}

    visit("", handle)
    handle.visititems(visit)
    return found


def read_hdf5_columns(path, columns=None):
    """The used columns of an HDF5 catalogue (needs h5py).

    The file holds one table: a compound dataset (fields = columns, as in the LDC's catalogue
    files) or a group of equal-length 1-D datasets; with several, the column map's ``table=PATH``
    entry chooses.  Column names are resolved and type-checked as for Parquet.
    """
    try:
        import h5py
    except ImportError:
        raise MissingDependencyError(f"{path}: reading HDF5 catalogues needs h5py (pip install h5py, or "
                                     "memforecast[build]); or convert the file to Parquet or text") from None
    try:
        with h5py.File(path, "r") as handle:
            tables = _hdf5_tables(handle, h5py)
    except OSError as error:
        raise CatalogueError(f"{path}: not a readable HDF5 file ({error})") from None
    wanted = (columns or {}).get("table")
    if wanted is not None:
        wanted = "/" + wanted.strip("/") if wanted.strip("/") else "/"
        if wanted not in tables:
            raise CatalogueError(f"{path}: no table {wanted!r}; the file's tables: {sorted(tables) or 'none'}")
        table = tables[wanted]
    elif len(tables) == 1:
        table = next(iter(tables.values()))
    else:
        raise CatalogueError(f"{path}: " + (f"{len(tables)} tables ({', '.join(sorted(tables))}); choose one with "
                                           "--columns table=PATH" if tables else
                                           "no table (a compound dataset, or a group of 1-D column datasets)"))
    names = list(table)
    sources = _column_sources(names, len(names), columns, path)
    used = _used_columns(sources, path, names)
    raw = {}
    for name in used:
        label = sources[name][1]
        values = np.asarray(table[label])
        if values.ndim != 1 or values.dtype.kind not in "iuf":
            raise CatalogueError(f"{path}: column {label!r} (used as {name}) has type {values.dtype} and shape "
                                 f"{values.shape}, not one number per event")
        raw[name] = values.astype(float)
    return raw


def aligned_spins(raw, path=""):
    """The z spin components and spin magnitudes from whichever spin columns a file has.

    Returns
    -------
    chi1z, chi2z, mag1, mag2 : ndarray
        Aligned spins and the magnitudes checked against 1 (``|chi_z|`` when only z is given,
        ``a`` for ``a, thS`` columns, the vector norm for vector spins).
    """
    out = []
    for k in ("1", "2"):
        if f"chi{k}x" in raw and f"chi{k}y" in raw and f"chi{k}z" in raw:
            z = raw[f"chi{k}z"]
            mag = np.sqrt(raw[f"chi{k}x"] ** 2 + raw[f"chi{k}y"] ** 2 + z ** 2)
        elif f"chi{k}z" in raw:
            z = raw[f"chi{k}z"]
            mag = np.abs(z)
        elif f"a{k}" in raw and f"thS{k}" in raw:
            a = raw[f"a{k}"]
            z = a * np.cos(raw[f"thS{k}"])
            mag = np.abs(a)
        else:
            raise CatalogueError(
                f"{path}: no spin columns for black hole {k}: need chi{k}z, or a{k} and thS{k} "
                f"(chi = a cos thS), or chi{k}x chi{k}y chi{k}z; the file has {sorted(raw)}")
        out.append((np.asarray(z, dtype=float), np.asarray(mag, dtype=float)))
    return out[0][0], out[1][0], out[0][1], out[1][1]


def validate_events(raw, path="", strict=False, lines=None, frame="source"):
    """Check one file's events; drop and count the bad ones, swap ``m1 < m2``.

    The ranges are those of :data:`memforecast.params.PARAMETER_RANGES` (component masses,
    redshift, spin magnitudes), the same that every other check of a binary uses.

    Parameters
    ----------
    raw : dict of ndarray
        Columns as read (``z``, ``m1``, ``m2`` and spin columns, see :func:`aligned_spins`).
    path : str
        For messages.
    strict : bool
        Raise :class:`CatalogueError` at the first faulty event instead of dropping it.
    lines : ndarray of int, optional
        The file line of each event (text files), named by strict mode; without it the
        message names the 0-based table row.
    frame : {"source", "detector"}
        Frame of ``m1``, ``m2``; detector-frame masses are divided by ``1 + z``.

    Returns
    -------
    columns : dict of ndarray
        ``z, m1, m2, chi1z, chi2z`` of the kept events, source-frame ``m1 >= m2``.
    dropped : dict
        ``{reason: count}``, only reasons that occurred.
    swapped : int
    """
    missing = [name for name in EVENT_COLUMNS if name not in raw]
    if missing:
        raise CatalogueError(f"{path}: missing column(s) {missing}; the file has {sorted(raw)} "
                             "(need z, source-frame m1 m2 [Msun] and spins)")
    if frame not in MASS_FRAMES:
        raise CatalogueError(f"{path}: mass frame {frame!r} is neither 'source' nor 'detector'")
    z, m1, m2 = (np.asarray(raw[n], dtype=float) for n in EVENT_COLUMNS)
    chi1, chi2, mag1, mag2 = aligned_spins(raw, path)
    with np.errstate(invalid="ignore"):
        tests = {
            "non_finite": ~(np.isfinite(z) & np.isfinite(m1) & np.isfinite(m2) & np.isfinite(chi1)
                            & np.isfinite(chi2) & np.isfinite(mag1) & np.isfinite(mag2)),
            "non_positive_mass": ~(in_range("component_mass", m1) & in_range("component_mass", m2)),
            "non_positive_redshift": ~in_range("redshift", z),
            "spin_above_1": ~(in_range("spin_magnitude", mag1) & in_range("spin_magnitude", mag2)),
        }
    keep = np.ones(z.size, dtype=bool)
    dropped = {}
    for reason in DROP_REASONS:
        bad = tests[reason] & keep
        count = int(np.count_nonzero(bad))
        if count:
            if strict:
                row = int(np.flatnonzero(bad)[0])
                where = f"line {int(lines[row])}" if lines is not None else f"row {row} (0-based)"
                values = {n: float(v[row]) for n, v in (("z", z), ("m1", m1), ("m2", m2), ("chi1z", chi1),
                                                        ("chi2z", chi2))}
                raise CatalogueError(f"{path}: {where} fails the check {reason!r} ({values}); "
                                     f"{count} events fail it; fix the file or read it without --strict "
                                     "to drop and count them")
            dropped[reason] = count
            keep &= ~bad
    z, m1, m2, chi1, chi2 = (a[keep] for a in (z, m1, m2, chi1, chi2))
    if frame == "detector":
        m1, m2 = m1 / (1.0 + z), m2 / (1.0 + z)
    swap = m1 < m2
    swapped = int(np.count_nonzero(swap))
    m1, m2 = np.where(swap, m2, m1), np.where(swap, m1, m2)
    chi1, chi2 = np.where(swap, chi2, chi1), np.where(swap, chi1, chi2)
    return dict(z=z, m1=m1, m2=m2, chi1z=chi1, chi2z=chi2), dropped, swapped


def read_catalogue(path, columns=None, strict=False):
    """Read and validate one 1-year catalogue file (format from its name ending).

    Parameters
    ----------
    path : str
    columns : dict, optional
        Column map (see :func:`parse_column_map`; its ``frame`` entry applies to every format).
    strict : bool
        See :func:`validate_events`.

    Returns
    -------
    Catalogue
    """
    if not os.path.isfile(path):
        raise CatalogueError(f"{path}: no such catalogue file")
    kind = catalogue_format(path)
    if kind is None:
        raise CatalogueError(f"{path}: not a catalogue file name; accepted: {accepted_endings()}")
    meta, lines = {}, None
    if kind == "parquet":
        raw, meta = read_parquet_columns(path, columns)
    elif kind == "hdf5":
        raw = read_hdf5_columns(path, columns)
    else:
        raw, lines = read_text_columns(path, columns)
    n_read = len(raw["z"])
    kept, dropped, swapped = validate_events(raw, path, strict=strict, lines=lines, frame=mass_frame(columns))
    return Catalogue(path=path, n_read=n_read, dropped=dropped, swapped=swapped, meta=meta,
                     checksum=file_checksum(path), **kept)


def _directory_entries(directory):
    """Non-hidden entries of a directory: (catalogue files, other files, documentation files, subdirectories)."""
    catalogues, others, documentation, subdirectories = [], [], [], []
    for name in sorted(os.listdir(directory)):
        full = os.path.join(directory, name)
        if name.startswith((".", "__")):
            continue
        if os.path.isdir(full):
            subdirectories.append(full)
        elif is_documentation(name):
            documentation.append(name)
        elif catalogue_format(name):
            catalogues.append(full)
        else:
            others.append(name)
    return catalogues, others, documentation, subdirectories


def catalogue_files(directory):
    """The catalogue files of a model directory, sorted by name.

    Raises
    ------
    CatalogueError
        If the directory holds a file that is neither a catalogue nor documentation (it is named,
        with the accepted endings), or no catalogue file at all.
    """
    if not os.path.isdir(directory):
        raise CatalogueError(f"{directory}: no such catalogue directory")
    catalogues, others, _, _ = _directory_entries(directory)
    if others:
        one = len(others) == 1
        raise CatalogueError(f"{directory}: {', '.join(others)} {'is not a catalogue file' if one else 'are not catalogue files'} "
                             f"(accepted: {accepted_endings()}); remove or rename {'it' if one else 'them'}")
    if not catalogues:
        raise CatalogueError(f"{directory}: no catalogue files (accepted: {accepted_endings()})")
    return catalogues


#: Threads that read a model's files at once (Parquet and the decompressors release the GIL).
READ_THREADS = 4


def _read_each(files, columns, strict):
    """:func:`read_catalogue` of each file, in order, several at a time; the first failing file's error is raised."""
    if len(files) < 2:
        return [read_catalogue(path, columns=columns, strict=strict) for path in files]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=min(READ_THREADS, len(files)), thread_name_prefix="memforecast-read") as pool:
        futures = [pool.submit(read_catalogue, path, columns=columns, strict=strict) for path in files]
        return [future.result() for future in futures]


def read_model(directory, columns=None, strict=False, name=None):
    """Read a population model: every 1-year file in ``directory``.

    Parameters
    ----------
    directory : str
    columns : dict, optional
        Column map (see :func:`parse_column_map`).
    strict : bool
        See :func:`validate_events`.
    name : str, optional
        Model name (default: the directory's name).

    Returns
    -------
    PopulationModel
    """
    files = catalogue_files(directory)
    years = _read_each(files, columns, strict)
    meta = years[0].meta.get("preset", {}) if years[0].meta else {}
    synthetic = all(bool(cat.meta.get("synthetic")) for cat in years)
    return PopulationModel(name=name or os.path.basename(os.path.normpath(directory)), directory=directory,
                           years=years, synthetic=synthetic, meta=meta,
                           skipped=_directory_entries(directory)[2])


def model_directories(root):
    """Model directories under ``root``: ``root`` itself if it holds files other than documentation, else its
    subdirectories that hold any (sorted by name)."""
    if not os.path.isdir(root):
        raise CatalogueError(f"{root}: no such catalogue directory")
    catalogues, others, _, subdirectories = _directory_entries(root)
    if catalogues or others:
        return [root]
    found = [d for d in subdirectories if any(_directory_entries(d)[:2])]
    if not found:
        raise CatalogueError(f"{root}: neither catalogue files nor model directories holding them "
                             f"(accepted: {accepted_endings()})")
    return found
