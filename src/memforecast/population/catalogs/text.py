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
import itertools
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


#: Characters read from a text catalogue at once: the reader holds one block of text, whatever the file's size.
TEXT_READ_CHARS = 1 << 22
#: Data lines of a text catalogue parsed into numbers at once (their fields are held besides the columns returned).
TEXT_BLOCK_LINES = 1 << 16
#: The characters that end a line for :meth:`str.splitlines` (every one of them is whitespace to :meth:`str.strip`).
_LINE_BREAKS = "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"


def _read_error(path, error):
    """The :class:`CatalogueError` of a text file that cannot be decoded or decompressed."""
    if isinstance(error, UnicodeDecodeError):
        return CatalogueError(f"{path}: not a UTF-8 text file ({error}); text catalogues are tables of numbers "
                              "with a header line: save it as UTF-8 (e.g. `iconv -f cp1252 -t utf-8 FILE > NEW`, "
                              "for a file from Windows)")
    return CatalogueError(f"{path}: cannot be read or decompressed ({error})")


def _numbered_lines(handle):
    """``(line number, stripped text)`` of each non-blank line of ``handle``, read :data:`TEXT_READ_CHARS` at a
    time and numbered as ``handle.read().splitlines()`` numbers the whole text (a ``\\r\\n`` split between two
    reads is one line break)."""
    line_no, rest = 0, ""
    while True:
        block = handle.read(TEXT_READ_CHARS)
        if not block:
            break
        pieces = (rest + block).splitlines(keepends=True)
        last = pieces[-1]
        rest = pieces.pop() if last[-1] not in _LINE_BREAKS or last[-1] == "\r" else ""
        for piece in pieces:
            line_no += 1
            text = piece.strip()
            if text:
                yield line_no, text
    if rest:
        text = rest.strip()
        if text:
            yield line_no + 1, text


def read_text_columns(path, columns=None):
    """The used columns of a text catalogue, as floats, with the file line of each event.

    The file is read in blocks (:data:`TEXT_READ_CHARS` characters, :data:`TEXT_BLOCK_LINES` lines parsed at
    once): the columns, their values and every message are those of the whole text read at once, bit for bit.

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
    try:
        with _open_text(path) as handle:
            return _read_text_lines(path, _numbered_lines(handle), columns)
    except _SplitError as error:
        raise CatalogueError(f"{path}: line {error.line_no} ({len(error.line):,} characters) cannot be split into "
                             f"comma-separated fields ({error.error}); a line holds one event: check that the "
                             "file is not damaged or missing line breaks") from None
    except (UnicodeDecodeError, OSError, EOFError, lzma.LZMAError) as error:
        raise _read_error(path, error) from None


class _SplitError(Exception):
    """A line the csv module cannot split (a field beyond its size limit); named by the caller."""

    def __init__(self, line, error, line_no=None):
        super().__init__(line, error)
        self.line, self.error, self.line_no = line, error, line_no


def _splitter(delimiter):
    if delimiter == ",":
        def split(line):
            try:
                return [t.strip() for t in next(csv.reader([line]))]
            except csv.Error as error:
                raise _SplitError(line, error) from None
        return split
    return str.split


def _header(path, numbered, columns):
    """The file's leading comments and first other line: ``(split, header, header_line, first)``; ``first`` is
    the first data line ``(line number, text)`` (None when the file has none before its end)."""
    comments, first = [], None
    for item in numbered:
        if not item[1].startswith(COMMENT_PREFIXES):
            first = item
            break
        comments.append(item)
    # comma-separated if the first line that is not a comment has a comma (else whitespace)
    split = _splitter("," if first is not None and "," in first[1] else None)
    header, header_line = None, None
    if first is not None and _looks_like_header(_split_at(split, first)):
        (header_line, text), first = first, None
        header = _split_at(split, (header_line, text))
    elif comments:
        # the comment line that names the columns: as wide as the data, and naming the most known columns
        n_data = len(_split_at(split, first)) if first is not None else None
        names = set(KNOWN_COLUMNS) | {v for v in (columns or {}).values() if isinstance(v, str)}
        best = -1
        for line_no, text in comments:
            text = text.lstrip("".join(COMMENT_PREFIXES)).strip()
            line_split = split if first is not None else _splitter("," if "," in text else None)
            tokens = _split_at(line_split, (line_no, text))
            score = sum(t in names for t in tokens)
            if (n_data is None or len(tokens) == n_data) and _looks_like_header(tokens) and score > best:
                header_line, header, best = line_no, tokens, score
    return split, header, header_line, first


def _split_at(split, item):
    """``split`` of a numbered line; a line the csv module cannot split is named with its number."""
    try:
        return split(item[1])
    except _SplitError as error:
        error.line_no = item[0]
        raise


def _data_lines(first, numbered):
    """The data lines: ``first`` (if any), then every line of ``numbered`` that is not a comment."""
    if first is not None:
        yield first
    for line_no, text in numbered:
        if not text.startswith(COMMENT_PREFIXES):
            yield line_no, text


def _read_text_lines(path, numbered, columns):
    """:func:`read_text_columns` on the file's non-blank lines, ``numbered`` (an iterator of ``(number, text)``)."""
    split, header, header_line, first = _header(path, numbered, columns)
    if first is None and header is not None:  # a header line: the data start at the next line
        first = next(_data_lines(None, numbered), None)
    if header is None and not columns:
        if first is None:
            raise CatalogueError(f"{path}: the file is empty; a year without mergers keeps its header line")
        raise CatalogueError(f"{path}: the file has no header line; give a column-index map "
                             "(e.g. `columns=z=0,m1=1,m2=2,a1=3,a2=4,thS1=5,thS2=6`)", parameter="columns")
    n_fields = len(header) if header is not None else (len(_split_at(split, first)) if first is not None else None)
    sources = column_sources(header, n_fields, columns, path)
    available = list(header) if header is not None else f"{n_fields} unnamed columns"
    used = used_columns(sources, path, available)
    indices = [sources[name][0] for name in used]
    where = f"the header (line {header_line})" if header is not None else f"line {first[0] if first else 0}"
    blocks = [[] for _ in used]
    line_blocks, bad = [], {}   # bad: {column: (line, token)} of its first value that is not a number
    rows = _data_lines(first, numbered)
    while True:
        block = list(itertools.islice(rows, TEXT_BLOCK_LINES))
        if not block:
            break
        values = [[] for _ in used]
        line_numbers = np.empty(len(block), dtype=np.int64)
        for r, item in enumerate(block):
            fields = _split_at(split, item)
            if len(fields) != n_fields:
                raise CatalogueError(f"{path}: line {item[0]} has {len(fields)} columns, {where} has {n_fields}")
            for column, index in zip(values, indices):
                column.append(fields[index])
            line_numbers[r] = item[0]
        del block
        for c, column in enumerate(values):
            try:
                blocks[c].append(np.array(column, dtype=float))
            except ValueError:
                r = next(i for i, token in enumerate(column) if not is_number(token))
                bad.setdefault(c, (int(line_numbers[r]), column[r]))
                blocks[c].append(np.full(len(column), np.nan))
        line_blocks.append(line_numbers)
    if bad:  # the first used column holding a value that is not a number, at its first such line
        c = min(bad)
        index, label = sources[used[c]]
        raise CatalogueError(f"{path}: line {bad[c][0]}, column {index + 1} ({label!r}, used as {used[c]}): "
                             f"{bad[c][1]!r} is not a number") from None
    raw = RawColumns(labels={name: sources[name][1] for name in used})
    for name, parts in zip(used, blocks):
        raw[name] = _joined(parts, np.float64)
    return raw, _joined(line_blocks, np.int64)


def _joined(parts, dtype):
    """The blocks of one column as one array, each block freed once copied (``parts`` is emptied)."""
    out = np.empty(sum(p.size for p in parts), dtype=dtype)
    start = 0
    parts.reverse()
    while parts:
        part = parts.pop()
        out[start:start + part.size] = part
        start += part.size
    return out


def read_text(path, columns=None):
    """The text format's reader in the registry (the contract of
    :func:`~memforecast.population.catalogs.registry.register_format`)."""
    raw, lines = read_text_columns(path, columns)
    return raw, {}, lines
