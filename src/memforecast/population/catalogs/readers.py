"""Readers of 1-year MBHB catalogue files, with validation that counts what it changes.

A population model is a directory of 1-year files (docs/design.md §2.18).  Formats, by file-name ending:

* **Parquet** (``.parquet``, ``.pq``; our schema, :data:`PARQUET_COLUMNS`): ``z``,
  source-frame ``m1``, ``m2`` [Msun], aligned spins ``chi1z``, ``chi2z``; generator
  metadata under :data:`CATALOGUE_META_KEY`.  Each column used is checked by type
  (integer or floating point) before it is read.
* **Text with a named header** (``.txt``, ``.dat``, ``.cat``, ``.csv``, ``.tsv``), the LDC /
  Barausse et al. (2020) style read by ``np.genfromtxt(..., names=True)``: a line of column
  names, then one event per line, separated by whitespace or by commas.  The header is the
  first line, with or without a leading ``#`` or ``%``; further lines starting with either
  (:data:`COMMENT_PREFIXES`; ``%`` is the Fortran / IDL habit) are comments.  Any
  mix of numeric and non-numeric columns: only the columns used are parsed.  A file with
  only its header is a year with no mergers.
* **HDF5** (``.h5``, ``.hdf5``; needs h5py): one table, a compound dataset (the LDC's
  catalogue layout) or a group of 1-D column datasets; ``table=PATH`` in the column map
  chooses among several.  pandas' ``to_hdf`` frames are tables too: its default 'fixed' format
  (column names in ``block{i}_items``) and ``format="table", data_columns=True``; the plain
  'table' format, whose names only PyTables can read, is refused with the fix.
* **Headerless text** with a column-index map, e.g.
  ``{"z": 0, "m1": 1, "m2": 2, "a1": 3, "a2": 4, "thS1": 5, "thS2": 6}``.

Text files may be compressed (``.gz``, ``.bz2``, ``.xz``, e.g. ``year_3.dat.gz``); they are
read transparently.  A column map (:func:`parse_column_map`, ``--columns``) gives column
indices, renames header columns (``z=Redshift,m1=M1``) and may declare the masses
detector-frame (``frame=detector``: ``m = m_det / (1 + z)``, for the ``Redshifted...``
mass columns of public LISA MBHB releases) and the units of :data:`UNIT_OPTIONS`
(``angles=deg``, ``masses=log10``, ``redshift=Mpc``): :func:`check_units` refuses, before
validation, a column whose values look like another unit, and converts only what the map declares.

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
naming the first faulty event's line number (text) or table row (Parquet), every check it
fails, and how many events fail each.

Directories (:func:`catalogue_files`, :func:`catalog_layout`): every entry is read, is a model, or
is named with the reason it was not read.  In a model directory, documentation (``README*``,
``LICENSE*``, ``*.md``, ``*.rst``) and hidden entries (``.DS_Store``, ``.ipynb_checkpoints/``) are
passed over and listed in :attr:`PopulationModel.skipped`; any other file and any sub-directory is
refused by name.  Under a root of models (a directory without files of its own to read), each
sub-directory holding files is a model; the root's documentation, hidden entries, empty
directories, directories holding only documentation and directories holding only directories
(a model nested one level too deep) are listed in :attr:`ModelList.skipped`.
"""

from __future__ import annotations

import bz2
import csv
import gzip
import json
import lzma
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from memforecast.errors import InputError, MissingDependencyError
from memforecast.physics.params import in_range
from memforecast.runtime.provenance import file_checksum  # noqa: F401  (re-exported: catalogue and output checksums)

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
#: Spin azimuths: never used (spins are flattened to z) but read, when a file has them, to check their unit.
AZIMUTH_COLUMNS = ("phS1", "phS2")
KNOWN_COLUMNS = EVENT_COLUMNS + SPIN_COLUMNS + AZIMUTH_COLUMNS
#: Frames the component masses of a file can be in (the column map's ``frame=`` entry).
MASS_FRAMES = ("source", "detector")
#: Units a column map can declare (``angles=deg``, ``masses=log10``, ``redshift=Mpc``), the first the default.
#: ``angles``: of thS1 thS2 (and phS1 phS2); ``masses``: of m1 m2 (``log10`` for log10(m / Msun));
#: ``redshift``: what the z column holds (``Mpc``, ``Gpc``: luminosity distances, converted with Planck15).
UNIT_OPTIONS = {"angles": ("rad", "deg"), "masses": ("msun", "log10"), "redshift": ("z", "Mpc", "Gpc")}
#: Column-map entries that are options, not columns.
OPTION_KEYS = ("frame", "table") + tuple(UNIT_OPTIONS)
#: Lines of a text catalogue starting with one of these are comments (the first may name the columns).
COMMENT_PREFIXES = ("#", "%")
#: Plausibility limits of the unit checks (:func:`check_units`): polar angles in [0, pi], azimuths in
#: [-pi, 2 pi] (both conventions), each with this slack for values printed rounded (3.1416).
ANGLE_SLACK = 1e-3
#: A file whose every positive mass is below this [Msun] holds log10 masses, not solar masses: an MBH binary
#: of the forecast has a total mass >= 1e4 Msun (the grid's range), and log10 masses are ~1-11.
LOG10_MASS_LIMIT = 20.0
#: No MBH binary merges beyond this redshift (the first seeds form at z ~ 20-30); larger values are distances.
REDSHIFT_LIMIT = 100.0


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
        Generator metadata (Parquet files written by :mod:`memforecast.population.catalogs.synthetic`).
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
    skipped : dict
        ``{name: reason}`` of the directory's entries that were not read: documentation (README,
        ``*.md``) and hidden entries (``.DS_Store``, ``.ipynb_checkpoints/``).
    """

    name: str
    directory: str
    years: list[Catalogue]
    synthetic: bool = False
    meta: dict[str, Any] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)

    @property
    def n_files(self) -> int:
        return len(self.years)

    @property
    def label(self) -> str:
        """Name as shown in tables and figures (synthetic presets say so)."""
        return f"{self.name} (synthetic)" if self.synthetic else self.name

    def dropped(self) -> dict[str, int]:
        """``{reason: count}`` of validation drops summed over the files."""
        total: dict[str, int] = {}
        for cat in self.years:
            for reason, count in cat.dropped.items():
                total[reason] = total.get(reason, 0) + count
        return total

    @property
    def n_read(self) -> int:
        return sum(cat.n_read for cat in self.years)

    @property
    def n_swapped(self) -> int:
        return sum(cat.swapped for cat in self.years)


def parse_column_map(text):
    """Parse a column map: ``"z=0,m1=1,m2=2"`` -> ``{"z": 0, "m1": 1, "m2": 2}``.

    Values are column indices (0-based) or header names (``z=Redshift,m1=M1``); the entry
    ``frame=detector`` (or ``frame=source``, the default) says which frame the masses are in,
    ``table=PATH`` chooses the table of an HDF5 file, and the unit entries of
    :data:`UNIT_OPTIONS` say what the values are: ``angles=deg`` (spin angles in degrees,
    converted to radians), ``masses=log10`` (log10 of the mass in Msun, converted) or
    ``masses=msun`` (solar masses, however small: skips the log10 check), ``redshift=Mpc`` or
    ``Gpc`` (the z column holds luminosity distances, converted with Planck15) or ``redshift=z``
    (redshifts, however large: skips the distance check).  See :func:`check_units`.

    Raises
    ------
    CatalogueError
        For an entry that is not ``NAME=VALUE``, a name that is not a catalogue column or an option, or an
        option's value that is not one of its choices.
    """
    mapping = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        if "=" not in item:
            raise CatalogueError(f"column map entry {item!r} is not NAME=INDEX or NAME=HEADER_NAME "
                                 "(e.g. 'z=0,m1=1,m2=2,a1=3,...' or 'z=Redshift,frame=detector')")
        name, value = (s.strip() for s in item.split("=", 1))
        if not value:
            raise CatalogueError(f"column map entry {item!r}: nothing after '='; give a column index or a header "
                                 f"name (e.g. {name or 'z'}=0 or {name or 'z'}=Redshift), or drop the entry")
        if name in mapping:
            raise CatalogueError(f"column map entry {item!r}: {name!r} is given twice "
                                 f"({name}={mapping[name]!r} before); keep one")
        if name == "frame":
            if value not in MASS_FRAMES:
                raise CatalogueError(f"column map entry frame={value!r}: the masses' frame is 'source' or 'detector'")
            mapping[name] = value
            continue
        if name == "table":
            mapping[name] = value
            continue
        if name in UNIT_OPTIONS:
            allowed = {v.lower(): v for v in UNIT_OPTIONS[name]}
            if value.lower() not in allowed:
                raise CatalogueError(f"column map entry {item!r}: {name} is one of {', '.join(UNIT_OPTIONS[name])}")
            mapping[name] = allowed[value.lower()]
            continue
        if name not in KNOWN_COLUMNS:
            raise CatalogueError(f"column map entry {item!r}: {name!r} is not a catalogue column; "
                                 f"use {', '.join(KNOWN_COLUMNS)}, or the options {', '.join(OPTION_KEYS)}")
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
    """True for files of a model directory that document it (README, LICENSE, ``*.md``, ``*.rst``)."""
    lower = name.lower()
    return lower.startswith(DOCUMENTATION_PREFIXES) or lower.endswith(DOCUMENTATION_SUFFIXES)


def _column_sources(header, n_fields, columns, path):
    """Where each known column is: ``{name: (field index, label)}``.

    Header names that are known columns come first; the column map then adds or overrides
    (by index, or by a header name).
    """
    sources = {}
    if header is not None:
        by_index = {n for n, v in (columns or {}).items() if isinstance(v, int)}
        wanted = ({n for n in KNOWN_COLUMNS if n not in (columns or {})}
                  | {v for n, v in (columns or {}).items() if isinstance(v, str) and n not in OPTION_KEYS})
        for name in sorted(wanted - by_index):
            where = [i + 1 for i, h in enumerate(header) if h == name]
            if len(where) > 1:
                raise CatalogueError(f"{path}: the header names {name!r} {len(where)} times (columns "
                                     f"{', '.join(map(str, where))}); rename the duplicate, or choose one by its "
                                     f"0-based index (e.g. `columns={name}={where[0] - 1}`)", parameter="columns")
        for i, name in enumerate(header):
            if name in KNOWN_COLUMNS and name not in sources:
                sources[name] = (i, name)
    for name, source in (columns or {}).items():
        if name in OPTION_KEYS:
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
                             "e.g. `columns=z=Redshift,m1=Mass1,m2=Mass2`)", parameter="columns")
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
    return used + [name for name in AZIMUTH_COLUMNS if name in sources]


class RawColumns(dict):
    """Columns as read from one file, ``{name: float array}``, with ``labels``: the file's name (or index) of each."""

    def __init__(self, *args, labels=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.labels = dict(labels or {})

    def describe(self, name):
        """``column 'thS1'``, or ``column 'Theta1' (used as thS1)`` for a renamed or indexed column."""
        label = self.labels.get(name, name)
        return f"column {label!r}" + ("" if label == name else f" (used as {name})")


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
                             "with a header line: save it as UTF-8 (e.g. `iconv -f cp1252 -t utf-8 FILE > NEW`, "
                             "for a file from Windows)") from None
    except (OSError, EOFError, lzma.LZMAError) as error:
        raise CatalogueError(f"{path}: cannot be read or decompressed ({error})") from None


class _SplitError(Exception):
    """A line the csv module cannot split (a field beyond its size limit); named by the caller."""

    def __init__(self, line, error):
        super().__init__(line, error)
        self.line, self.error = line, error


def _splitter(delimiter):
    if delimiter == ",":
        def split(line):
            try:
                return [t.strip() for t in next(csv.reader([line]))]
            except csv.Error as error:
                raise _SplitError(line, error) from None
        return split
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
        different number of fields than the header, a used value that is not a number, a line
        that cannot be split into fields.
    """
    lines = _read_lines(path)
    try:
        return _read_text_lines(path, lines, columns)
    except _SplitError as error:
        line_no = next((i for i, text in enumerate(lines, start=1) if text.strip() == error.line), "?")
        raise CatalogueError(f"{path}: line {line_no} ({len(error.line):,} characters) cannot be split into "
                             f"comma-separated fields ({error.error}); a line holds one event: check that the "
                             "file is not damaged or missing line breaks") from None


def _read_text_lines(path, lines, columns):
    """:func:`read_text_columns` on the file's ``lines``."""
    numbered = [(i, line.strip()) for i, line in enumerate(lines, start=1) if line.strip()]
    comments = []
    while numbered and numbered[0][1].startswith(COMMENT_PREFIXES):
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
            text = text.lstrip("".join(COMMENT_PREFIXES)).strip()
            line_split = split if numbered else _splitter("," if "," in text else None)
            tokens = line_split(text)
            score = sum(t in names for t in tokens)
            if (n_data is None or len(tokens) == n_data) and _looks_like_header(tokens) and score > best:
                header_line, header, best = line_no, tokens, score
    if header is None and not columns:
        if not numbered:
            raise CatalogueError(f"{path}: the file is empty; a year without mergers keeps its header line")
        raise CatalogueError(f"{path}: the file has no header line; give a column-index map "
                             "(e.g. `columns=z=0,m1=1,m2=2,a1=3,a2=4,thS1=5,thS2=6`)", parameter="columns")
    rows = [(line_no, text) for line_no, text in numbered if not text.startswith(COMMENT_PREFIXES)]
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
    raw = RawColumns(labels={name: sources[name][1] for name in used})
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
    raw = RawColumns(labels={name: sources[name][1] for name in used})
    for name in used:
        column = table.column(sources[name][1])
        raw[name] = (np.full(len(column), np.nan) if pa.types.is_null(column.type)
                     else column.to_numpy(zero_copy_only=False).astype(float))
    return raw, meta


def _text(value):
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


def _pandas_fixed_frame(group, h5py):
    """The columns of a DataFrame that pandas' ``to_hdf`` wrote in its default 'fixed' format (PyTables).

    The group holds, per block of same-typed columns, ``block{i}_items`` (the column names) and
    ``block{i}_values`` (a 2-D array, stored transposed when its ``transposed`` attribute is set, i.e.
    rows x columns).  A block of Python objects (strings) is pickled by PyTables and not read: its
    columns are named, with type ``object`` and no values.
    """
    columns = {}
    for i in range(int(group.attrs.get("nblocks", 0))):
        items, values = group.get(f"block{i}_items"), group.get(f"block{i}_values")
        if not isinstance(items, h5py.Dataset) or not isinstance(values, h5py.Dataset):
            continue
        names = [_text(v) for v in items[()]]
        if values.ndim == 2 and values.dtype.kind in "iufb":
            data = values[()]
            data = data if int(values.attrs.get("transposed", 1)) else data.T  # -> rows x columns
            if data.shape[1] != len(names):
                continue
            columns.update({name: data[:, j] for j, name in enumerate(names)})
        else:
            columns.update({name: np.empty(0, dtype=object) for name in names})
    return columns


#: The message part for a pandas 'table'-format HDF5 file whose columns are stored in unnamed blocks.
PANDAS_TABLE_FIX = ("it was written by pandas (DataFrame.to_hdf, PyTables 'table' format), which stores the columns "
                    "in unnamed blocks (values_block_0, ...) whose names only PyTables can read; write it with "
                    "df.to_hdf(path, key=..., format='table', data_columns=True), or the default fixed format, or "
                    "df.to_parquet(path)")


def _hdf5_tables(handle, h5py):
    """The tables of an HDF5 file: compound datasets, groups of equal-length 1-D datasets (one per column), and
    the DataFrames pandas writes (``to_hdf``: a group whose ``pandas_type`` attribute is ``frame``, read by
    :func:`_pandas_fixed_frame`, or ``frame_table``, whose ``table`` is a compound dataset)."""
    found = {}
    pandas_groups = []

    def visit(name, obj):
        inside = next((g for g in pandas_groups if name.startswith(g + "/")), None)
        if inside is not None:  # a pandas group's own datasets: only its 'table' is a table
            if name == inside + "/table" and isinstance(obj, h5py.Dataset) and obj.dtype.names:
                found["/" + name] = {field: obj.fields(field)[()] for field in obj.dtype.names}
            return
        kind = _text(obj.attrs.get("pandas_type", "")) if isinstance(obj, h5py.Group) else ""
        if kind:
            pandas_groups.append(name)
            if kind == "frame":
                found["/" + name if name else "/"] = _pandas_fixed_frame(obj, h5py)
            return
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
                                           "`columns=table=PATH`" if tables else
                                           "no table (a compound dataset, or a group of 1-D column datasets)"),
                             parameter="columns")
    names = list(table)
    try:
        sources = _column_sources(names, len(names), columns, path)
        used = _used_columns(sources, path, names)
    except CatalogueError as error:
        if any(name.startswith("values_block_") for name in names):
            raise CatalogueError(f"{path}: no column names: the table has {names}; {PANDAS_TABLE_FIX}") from None
        raise
    raw = RawColumns(labels={name: sources[name][1] for name in used})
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


def unit_options(columns):
    """The unit entries of a column map (:data:`UNIT_OPTIONS`): ``{"angles": "deg", ...}``, only those given."""
    return {key: value for key, value in (columns or {}).items() if key in UNIT_OPTIONS}


def _first_bad(values, bad, lines):
    """Words naming the bad values of a column: how many, the first one's file line (text) or table row, its value."""
    row = int(np.flatnonzero(bad)[0])
    at = f"line {int(lines[row])}" if lines is not None else f"row {row} (0-based)"
    return f"{int(np.count_nonzero(bad))} of {values.size} values (the first at {at}: {values[row]:g})"


#: The angle columns :func:`check_units` checks: (columns, lowest, highest [rad], what they are).
_ANGLE_RANGES = ((("thS1", "thS2"), 0.0, np.pi, "a spin polar angle (from the orbital angular momentum)"),
                 (AZIMUTH_COLUMNS, -np.pi, 2 * np.pi, "a spin azimuth"))


def check_units(raw, path="", units=None, lines=None):
    """Refuse values in an unexpected unit, or convert those whose unit the column map declares.

    Each check looks at a whole column of one file; nothing is rescaled without being asked.

    ==============  ======================================  =============================================
    column          refused when (finite values)            named as; what the column map can say
    ==============  ======================================  =============================================
    ``thS1 thS2``   one outside [0, pi]                     degrees if all are in [0, 180]:
                                                            ``angles=deg`` converts them
    ``phS1 phS2``   one outside [-pi, 2 pi] (either         degrees if all are in [-180, 360]:
                    convention, [0, 2 pi] or [-pi, pi])     ``angles=deg`` converts them
    ``m1 m2``       every positive mass below               log10(m / Msun): ``masses=log10`` converts;
                    :data:`LOG10_MASS_LIMIT` (20 Msun)      ``masses=msun`` keeps them as they are
    ``z``           one above :data:`REDSHIFT_LIMIT`        luminosity distances: ``redshift=Mpc`` or
                    (100)                                   ``Gpc`` converts them (Planck15);
                                                            ``redshift=z`` keeps them as they are
    ==============  ======================================  =============================================

    Angles have :data:`ANGLE_SLACK` of slack (a rounded pi, 3.1416).  NaN, infinite and non-positive
    values are left to :func:`validate_events`, which drops and counts them.

    Parameters
    ----------
    raw : dict of ndarray
        Columns as read (a :class:`RawColumns` names the file's own columns in messages).
    path : str
        For messages.
    units : dict, optional
        The column map's unit entries (:func:`unit_options`); a key not given is checked.
    lines : ndarray of int, optional
        The file line of each event (text files), for messages.

    Returns
    -------
    RawColumns
        The columns with the declared conversions applied (``raw`` itself is not changed).

    Raises
    ------
    CatalogueError
        Naming the file, the column, how many values fail and the first, the likely unit and the fix.
    """
    units = dict(units or {})
    out = RawColumns(raw, labels=getattr(raw, "labels", None))
    for name, values in out.items():
        out[name] = np.asarray(values, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        _check_angles(out, path, units.get("angles", "rad") == "deg", lines)
        _check_masses(out, path, units.get("masses"), lines)
        _check_redshifts(out, path, units.get("redshift"), lines)
    return out


def _check_angles(out, path, degrees, lines):
    for names, low, high, what in _ANGLE_RANGES:
        for name in (n for n in names if n in out):
            given = out[name]
            values = np.deg2rad(given) if degrees else given
            bad = np.isfinite(values) & ((values < low - ANGLE_SLACK) | (values > high + ANGLE_SLACK))
            out[name] = values
            if not bad.any():
                continue
            lo, hi = (np.rad2deg(low), np.rad2deg(high)) if degrees else (low, high)
            unit = "deg (angles=deg)" if degrees else "rad"
            message = (f"{path}: {out.describe(name)} is {what}, in [{lo:.4g}, {hi:.4g}] {unit}, but "
                       f"{_first_bad(given, bad, lines)} are outside it")
            if degrees:
                raise CatalogueError(f"{message}; fix the column")
            as_degrees = np.isfinite(given) & ((given < np.rad2deg(low) - ANGLE_SLACK)
                                               | (given > np.rad2deg(high) + ANGLE_SLACK))
            raise CatalogueError(f"{message}; " + ("they look like degrees: add angles=deg to `columns` to convert "
                                                   "them (e.g. `columns=angles=deg`)" if not as_degrees.any() else
                                                   "neither radians nor degrees: fix the column"),
                                 parameter="columns")


def _check_masses(out, path, unit, lines):
    names = [n for n in ("m1", "m2") if n in out]
    if unit == "log10":
        for name in names:
            bad = np.isfinite(out[name]) & (out[name] >= LOG10_MASS_LIMIT)
            if bad.any():
                raise CatalogueError(f"{path}: {out.describe(name)} holds log10(m / Msun) (masses=log10), but "
                                     f"{_first_bad(out[name], bad, lines)} are {LOG10_MASS_LIMIT:g} or more "
                                     f"(10^{LOG10_MASS_LIMIT:g} Msun); remove masses=log10 if the column is in Msun")
            out[name] = 10.0 ** out[name]
        return
    if unit == "msun" or not names:
        return
    positive = np.concatenate([out[n][np.isfinite(out[n]) & (out[n] > 0)] for n in names])
    if positive.size and positive.max() < LOG10_MASS_LIMIT:
        columns = " and ".join(out.describe(n) for n in names)
        raise CatalogueError(f"{path}: every mass in {columns} is below {LOG10_MASS_LIMIT:g} Msun (the largest "
                             f"{positive.max():g}): they look like log10(m / Msun), as no MBH binary is that light; "
                             "add masses=log10 to `columns` to convert them, or masses=msun if they are solar masses",
                             parameter="columns")


def _check_redshifts(out, path, unit, lines):
    if "z" not in out or unit == "z":
        return
    z = out["z"]
    if unit in ("Mpc", "Gpc"):
        from memforecast.physics.params import redshift_from_distance

        distance = z * (1e3 if unit == "Gpc" else 1.0)
        usable = np.isfinite(distance) & (distance > 0)  # others stay as they are: dropped and counted later
        converted = z.copy()
        if usable.any():
            try:
                converted[usable] = redshift_from_distance(distance[usable])
            except InputError as error:
                raise CatalogueError(f"{path}: {out.describe('z')} as luminosity distances in {unit} "
                                     f"(redshift={unit}): {error}") from None
        out["z"] = converted
        z = converted
    bad = np.isfinite(z) & (z > REDSHIFT_LIMIT)
    if bad.any():
        if unit in ("Mpc", "Gpc"):
            raise CatalogueError(f"{path}: {out.describe('z')} as luminosity distances in {unit} gives {_first_bad(z, bad, lines)} "
                                 f"above redshift {REDSHIFT_LIMIT:g}; check the distance unit")
        raise CatalogueError(f"{path}: {out.describe('z')} is the redshift, but {_first_bad(z, bad, lines)} are above "
                             f"{REDSHIFT_LIMIT:g}, where no MBH binary merges: they look like luminosity distances; "
                             "add redshift=Mpc (or redshift=Gpc) to `columns` to convert them with Planck15, or "
                             "redshift=z if they are redshifts", parameter="columns")


def validate_events(raw, path="", strict=False, lines=None, frame="source", units=None):
    """Check one file's events; drop and count the bad ones, swap ``m1 < m2``.

    The ranges are those of :data:`memforecast.physics.params.PARAMETER_RANGES` (component masses,
    redshift, spin magnitudes), the same that every other check of a binary uses.

    Parameters
    ----------
    raw : dict of ndarray
        Columns as read (``z``, ``m1``, ``m2`` and spin columns, see :func:`aligned_spins`).
    path : str
        For messages.
    strict : bool
        Raise :class:`CatalogueError` instead of dropping faulty events, naming the first faulty
        event of the file (its line, every check it fails) and how many fail each check.
    lines : ndarray of int, optional
        The file line of each event (text files), named by strict mode; without it the
        message names the 0-based table row.
    frame : {"source", "detector"}
        Frame of ``m1``, ``m2``; detector-frame masses are divided by ``1 + z``.
    units : dict, optional
        The column map's unit entries, for :func:`check_units`, which runs first.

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
    raw = check_units(raw, path, units, lines)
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
            dropped[reason] = count
            keep &= ~bad
    if strict and dropped:
        row = int(np.flatnonzero(~keep)[0])  # the first faulty event of the file, whichever check it fails
        where = f"line {int(lines[row])}" if lines is not None else f"row {row} (0-based)"
        failed = [reason for reason in DROP_REASONS if tests[reason][row]]
        failed = failed[:1] if failed[0] == "non_finite" else failed  # a NaN fails the range checks too
        values = {n: float(v[row]) for n, v in (("z", z), ("m1", m1), ("m2", m2), ("chi1z", chi1), ("chi2z", chi2))}
        counts = ", ".join(f"{reason} {count}" for reason, count in dropped.items())
        raise CatalogueError(f"{path}: {where} fails the check{'s' if len(failed) > 1 else ''} "
                             f"{', '.join(map(repr, failed))} ({values}); it is the first of "
                             f"{int(np.count_nonzero(~keep))} faulty events ({counts}); fix the file or read it "
                             "without `strict` to drop and count them", parameter="strict")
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
    kept, dropped, swapped = validate_events(raw, path, strict=strict, lines=lines, frame=mass_frame(columns),
                                             units=unit_options(columns))
    return Catalogue(path=path, n_read=n_read, dropped=dropped, swapped=swapped, meta=meta,
                     checksum=file_checksum(path), **kept)


#: Why an entry under a catalogue directory is not read (values of :attr:`PopulationModel.skipped`).
SKIPPED_HIDDEN = "hidden: its name starts with '.' or '__'"
SKIPPED_DOCUMENTATION = "documentation"


def _directory_entries(directory):
    """A directory's entries: (catalogue files, other files, subdirectories, ``{name: reason}`` of those passed over).

    Hidden entries (names starting with ``.`` or ``__``: ``.DS_Store``, ``.ipynb_checkpoints/``,
    ``__pycache__/``) and documentation (:func:`is_documentation`) are passed over, and named;
    directory names end with ``/``.
    """
    catalogues, others, subdirectories, skipped = [], [], [], {}
    for name in sorted(os.listdir(directory)):
        full = os.path.join(directory, name)
        is_dir = os.path.isdir(full)
        if name.startswith((".", "__")):
            skipped[name + "/" * is_dir] = SKIPPED_HIDDEN
        elif is_dir:
            subdirectories.append(full)
        elif is_documentation(name):
            skipped[name] = SKIPPED_DOCUMENTATION
        elif catalogue_format(name):
            catalogues.append(full)
        else:
            others.append(name)
    return catalogues, others, subdirectories, skipped


def describe_skipped(skipped):
    """``"README.md (documentation), .DS_Store (hidden: ...)"``: the entries passed over, for a summary line."""
    return "; ".join(f"{name} ({reason})" for name, reason in skipped.items())


def _check_directory(path):
    """Refuse a catalogue path that is not a directory: a file is named as one, with its directory as the fix."""
    if os.path.isfile(path):
        parent = os.path.dirname(os.path.abspath(path))
        raise CatalogueError(f"{path}: is a file; a model is a directory of 1-year files (every catalogue file in it "
                             f"is read): name its directory instead, e.g. `catalog={parent}`", parameter="catalog")
    if not os.path.isdir(path):
        raise CatalogueError(f"{path}: no such catalogue directory")


def catalogue_files(directory):
    """The catalogue files of a model directory, sorted by name.

    A model directory holds its 1-year files and nothing else to read: documentation and hidden entries
    are passed over (and named in :attr:`PopulationModel.skipped`); any other file, and any
    sub-directory, is refused by name.  A sub-directory is not a part of the model: its files are
    either years of this model (move them up) or another model (move the directory beside this one,
    and give their parent as the catalogue root).

    Raises
    ------
    CatalogueError
        If ``directory`` is a file or missing, or holds a file that is neither a catalogue nor
        documentation (named, with the accepted endings), a sub-directory (named, with the fix), or no
        catalogue file at all.
    """
    _check_directory(directory)
    catalogues, others, subdirectories, _ = _directory_entries(directory)
    if others:
        one = len(others) == 1
        raise CatalogueError(f"{directory}: {', '.join(others)} {'is not a catalogue file' if one else 'are not catalogue files'} "
                             f"(accepted: {accepted_endings()}); remove or rename {'it' if one else 'them'}")
    if subdirectories and catalogues:
        names = ", ".join(os.path.basename(d) + "/" for d in subdirectories)
        one = len(subdirectories) == 1
        raise CatalogueError(
            f"{directory}: sub-director{'y' if one else 'ies'} {names} would not be read: a model is one directory of "
            "1-year files, with no sub-directories; move the files up if they are years of this model, or move the "
            f"director{'y' if one else 'ies'} beside it as a model of its own (and give their parent as `catalog`), "
            "or hide it (a name starting with '.')", parameter="catalog")
    if not catalogues:
        nested = (f"; its sub-directories ({', '.join(os.path.basename(d) + '/' for d in subdirectories)}) may be "
                  "models: give this directory as the catalogue root (load_models)" if subdirectories else "")
        raise CatalogueError(f"{directory}: no catalogue files (accepted: {accepted_endings()}){nested}")
    return catalogues


#: Threads that read a model's files at once (Parquet and the decompressors release the GIL).
READ_THREADS = 4


def _read_each(files, columns, strict, executor=None):
    """:func:`read_catalogue` of each file, in order, several at a time (default: :data:`READ_THREADS`
    threads, or ``executor``); the first failing file's error is raised."""
    import functools

    from ...runtime.executors import ThreadExecutor

    if executor is None:
        if len(files) < 2:
            return [read_catalogue(path, columns=columns, strict=strict) for path in files]
        executor = ThreadExecutor(min(READ_THREADS, len(files)), name="memforecast-read")
    return executor.map(functools.partial(read_catalogue, columns=columns, strict=strict), files)


def read_model(directory, columns=None, strict=False, name=None, executor=None):
    """Read a population model: every 1-year file in ``directory`` (see :func:`catalogue_files`).

    Parameters
    ----------
    directory : str
    columns : dict, optional
        Column map (see :func:`parse_column_map`).
    strict : bool
        See :func:`validate_events`.
    name : str, optional
        Model name (default: the directory's name).
    executor : memforecast.runtime.executors.Executor, optional
        Where the files are read (default: :data:`READ_THREADS` threads of this process); the
        catalogues do not depend on it.

    Returns
    -------
    PopulationModel
    """
    files = catalogue_files(directory)
    years = _read_each(files, columns, strict, executor)
    meta = years[0].meta.get("preset", {}) if years[0].meta else {}
    synthetic = all(bool(cat.meta.get("synthetic")) for cat in years)
    return PopulationModel(name=name or os.path.basename(os.path.normpath(directory)), directory=directory,
                           years=years, synthetic=synthetic, meta=meta,
                           skipped=_directory_entries(directory)[3])


class ModelList(list["PopulationModel"]):
    """The models read from a catalogue root (:func:`memforecast.population.catalogs.load_models`), a list.

    Attributes
    ----------
    root : str
    skipped : dict
        ``{name: reason}`` of the root's entries that are neither models nor read (documentation,
        hidden entries, directories without files); empty when the root is itself a model.
    """

    def __init__(self, models: Iterable[PopulationModel] = (), root: str | os.PathLike[str] = "",
                 skipped: Mapping[str, str] | None = None) -> None:
        super().__init__(models)
        self.root = root
        self.skipped = dict(skipped or {})


def catalog_layout(root):
    """The model directories under a catalogue root, and the root's entries that are not models.

    ``root`` is itself the one model if it holds any file that is not documentation or hidden;
    otherwise each sub-directory holding such files is a model (sorted by name), and every other
    entry is named with its reason: documentation, hidden, an empty directory, a directory with only
    documentation, or a directory holding only directories (models are one level below the root: a
    deeper one is read by giving its parent as the root).  A model directory's own sub-directories
    are refused by :func:`catalogue_files`.

    Returns
    -------
    directories : list of str
    skipped : dict
        ``{name: reason}`` (directory names end with ``/``).
    """
    _check_directory(root)
    catalogues, others, subdirectories, skipped = _directory_entries(root)
    if catalogues or others:
        return [root], {}
    found = []
    for directory in subdirectories:
        files, other_files, nested, passed = _directory_entries(directory)
        name = os.path.basename(directory) + "/"
        if files or other_files:
            found.append(directory)
        elif nested:
            skipped[name] = ("no files, only directories: a model is a directory of 1-year files directly under the "
                             f"catalogue root; to read the models in it, give --catalog {directory}")
        elif passed:
            skipped[name] = f"no catalogue files, only {', '.join(passed)}"
        else:
            skipped[name] = "empty"
    if not found:
        raise CatalogueError(f"{root}: neither catalogue files nor model directories holding them "
                             f"(accepted: {accepted_endings()})" + (f"; passed over: {describe_skipped(skipped)}"
                                                                     if skipped else ""))
    return found, dict(sorted(skipped.items()))
