"""Text catalogues: a header of names (the LDC / Barausse et al. 2020 style), or headerless with a column map.

* **Text with a named header** (:data:`TEXT_SUFFIXES`), the style read by
  ``np.genfromtxt(..., names=True)``: a line of column names, then one event per line, separated
  by whitespace or by commas.  The header is the first line, with or without a leading ``#`` or
  ``%``; further lines starting with either (:data:`COMMENT_PREFIXES`; ``%`` is the Fortran / IDL
  habit) are comments.  Any mix of numeric and non-numeric columns: only the columns used are
  parsed.  A file with only its header is a year with no mergers.
* **Headerless text** with a column-index map, e.g.
  ``{"z": 0, "m1": 1, "m2": 2, "a1": 3, "a2": 4, "thS1": 5, "thS2": 6}``.

Text files may be compressed (:data:`COMPRESSIONS`: ``.gz``, ``.bz2``, ``.xz``, e.g.
``year_3.dat.gz``); they are read transparently.  :func:`read_text` is the format's reader in the
registry (:mod:`~memforecast.population.catalogs.registry`).
"""

from __future__ import annotations

import bz2
import csv
import gzip
import lzma

import numpy as np

from memforecast.errors import CatalogueError

from .columns import KNOWN_COLUMNS, RawColumns, column_sources, is_number, used_columns

#: File-name endings of text catalogues.
TEXT_SUFFIXES = (".txt", ".dat", ".cat", ".csv", ".tsv")
#: Compressions of text files read transparently (file-name ending -> opener).
COMPRESSIONS = {".gz": gzip.open, ".bz2": bz2.open, ".xz": lzma.open}
#: Lines of a text catalogue starting with one of these are comments (the first may name the columns).
COMMENT_PREFIXES = ("#", "%")


def _looks_like_header(tokens):
    """A line of column names: mostly not numbers (a data row may hold a few string labels)."""
    return bool(tokens) and sum(is_number(t) for t in tokens) < 0.5 * len(tokens)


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
        Column map (:func:`~memforecast.population.catalogs.columns.parse_column_map`): ``{name: index}`` for a headerless file,
        ``{name: header_name}`` to rename header columns.  Without it the first line must be a
        header of names.

    Returns
    -------
    raw : dict of ndarray
        ``z``, ``m1``, ``m2`` and the spin columns used (see :func:`~memforecast.population.catalogs.events.aligned_spins`).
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
    sources = column_sources(header, n_fields, columns, path)
    available = list(header) if header is not None else f"{n_fields} unnamed columns"
    used = used_columns(sources, path, available)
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
            r = next(i for i, token in enumerate(column) if not is_number(token))
            index, label = sources[name]
            raise CatalogueError(f"{path}: line {line_numbers[r]}, column {index + 1} ({label!r}, used as {name}): "
                                 f"{column[r]!r} is not a number") from None
    return raw, line_numbers


def read_text(path, columns=None):
    """The text format's reader in the registry (the contract of
    :func:`~memforecast.population.catalogs.registry.register_format`)."""
    raw, lines = read_text_columns(path, columns)
    return raw, {}, lines
