"""The catalogue formats, by file-name ending: one reader per format, and :func:`~memforecast.population.catalogs.registry.register_format` for one's own.

A format is a name, the file-name endings it claims and a reader (the contract of
:func:`~memforecast.population.catalogs.registry.register_format`).  Built in, in this order: ``parquet`` (:mod:`.parquet`), ``hdf5``
(:mod:`.hdf5`) and ``text`` (:mod:`.text`, the one format that also reads its endings compressed,
``year_3.dat.gz``).  A file's format is that of the longest registered ending its name ends with
(case-insensitively); failing that, for a name ending in a compression
(:data:`~memforecast.population.catalogs.text.COMPRESSIONS`), that of the longest ending before the
compression among the formats read compressed.  Any other file is no catalogue: a model directory
refuses it by name, with :func:`accepted_endings`.  An ending belongs to one format; a second claim
is refused unless it says ``replace=True`` (docs/usage.md, "Your own format").
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable

from memforecast.errors import CatalogueError, InputError

from .hdf5 import HDF5_SUFFIXES, read_hdf5
from .parquet import PARQUET_SUFFIXES, read_parquet
from .text import COMPRESSIONS, TEXT_SUFFIXES, read_text


@dataclasses.dataclass(frozen=True)
class CatalogueFormat:
    """A registered catalogue format (:func:`~memforecast.population.catalogs.registry.register_format`).

    Attributes
    ----------
    name : str
    endings : tuple of str
        The file-name endings it claims, lower-case, with the dot.
    reader : callable
        ``reader(path, columns) -> (raw, meta, lines)`` (see :func:`~memforecast.population.catalogs.registry.register_format`).
    compressed : bool
        Whether it also reads its endings followed by a compression (``.gz``, ``.bz2``, ``.xz``).
    """

    name: str
    endings: tuple
    reader: Callable
    compressed: bool = False

    def read(self, path, columns=None):
        """``(raw, meta, lines)`` of one file, from the reader (``meta`` is ``{}`` for ``None``)."""
        result = self.reader(path, columns)
        if not (isinstance(result, tuple) and len(result) == 3):
            raise TypeError(f"the reader of catalogue format {self.name!r} returned {type(result).__name__}, not "
                            "(raw, meta, lines); see memforecast.population.catalogs.register_format")
        raw, meta, lines = result
        return raw, ({} if meta is None else meta), lines

    def claims(self):
        """The endings this format reads: its own and, if ``compressed``, each followed by a compression."""
        compressed = [e + c for e in self.endings for c in COMPRESSIONS] if self.compressed else []
        return list(self.endings) + compressed


#: The registered formats by name, in registration order (the order of :func:`accepted_endings`).
_FORMATS = {}


def _endings(endings):
    """``endings`` as a tuple of lower-case endings, or :class:`InputError` naming the one that is not."""
    given = (endings,) if isinstance(endings, str) else tuple(endings)
    if not given:
        raise InputError("`endings` is empty; give the file-name endings of the format, e.g. ['.npz']",
                         parameter="endings")
    out = []
    for ending in given:
        if not isinstance(ending, str) or not ending.startswith(".") or len(ending) < 2 or os.sep in ending:
            raise InputError(f"`endings`: {ending!r} is not a file-name ending; give it with its dot, e.g. '.npz'",
                             parameter="endings")
        if ending.lower() in COMPRESSIONS:
            raise InputError(f"`endings`: {ending!r} is a compression, not a format; give the whole ending (e.g. "
                             f"'.npz{ending.lower()}'), or `compressed=True` to read the format's endings compressed",
                             parameter=("endings", "compressed"))
        out.append(ending.lower())
    return tuple(dict.fromkeys(out))


def register_format(name, endings, reader, *, compressed=False, replace=False):
    """Register a catalogue format: model directories then read files with these endings with ``reader``.

    Every reading path takes it from then on, in this process and in the executors that read a model's
    files (:func:`~memforecast.population.catalogs.read_model` hands each file's format to them):
    :func:`~memforecast.population.catalogs.load_models`, ``read_model``, ``read_catalogue`` and the
    directory checks.  The columns a reader returns are unit-checked
    (:func:`~memforecast.population.catalogs.units.check_units`) and validated
    (:func:`~memforecast.population.catalogs.events.validate_events`) as for every format.

    Parameters
    ----------
    name : str
        The format's name (built in: ``"parquet"``, ``"hdf5"``, ``"text"``).
    endings : str or iterable of str
        The file-name endings it claims, with the dot (``".npz"``, ``".cat.json"``); matched
        case-insensitively, the longest first.
    reader : callable
        ``reader(path, columns) -> (raw, meta, lines)``, called once per file:

        * ``path`` (str): the file; it exists.
        * ``columns`` (dict or ``None``): the column map
          (:func:`~memforecast.population.catalogs.columns.parse_column_map`), options included.  A
          reader may apply its renames and indices
          (:func:`~memforecast.population.catalogs.columns.select_columns` does) or ignore them; the
          ``frame`` and unit entries are applied after it.
        * ``raw`` (dict of 1-D arrays, one value per event): ``z``, source-frame ``m1``, ``m2`` [Msun]
          and one spin set per hole (``chi1z``; ``a1`` and ``thS1``; or ``chi1x chi1y chi1z``); every
          column in it must hold numbers.  A missing column is refused by validation, naming the file.
        * ``meta`` (dict or ``None``): the file's metadata, kept as ``Catalogue.meta``.
        * ``lines`` (1-D int array or ``None``): the file line of each event, which messages name
          (``None``: they name the 0-based row).

        A file it cannot read raises :class:`~memforecast.errors.CatalogueError` naming the file and the
        fix.  It may run on several threads at once.
    compressed : bool
        Also read the endings followed by a compression (``year_3.npz.gz``); the reader opens them.
    replace : bool
        Take over a registered name (the old format is dropped) or endings (they leave their format,
        which keeps its others); without it, either is refused.

    Returns
    -------
    CatalogueFormat

    Raises
    ------
    InputError
        A name or an ending registered already (without ``replace``), an ending without its dot or that is a
        compression, or a reader that is not callable.

    Examples
    --------
    >>> import numpy as np
    >>> from memforecast.population.catalogs import register_format, select_columns
    >>> def read_npz(path, columns):
    ...     with np.load(path) as data:
    ...         return select_columns({k: data[k] for k in data.files}, columns, path), {}, None
    >>> register_format("npz", ".npz", read_npz)  # doctest: +SKIP
    """
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"`name` must be a non-empty string, got {name!r}", parameter="name")
    if not callable(reader):
        raise InputError(f"`reader` must be a function reader(path, columns) -> (raw, meta, lines), got {reader!r}",
                         parameter="reader")
    new = CatalogueFormat(name, _endings(endings), reader, bool(compressed))
    claims = new.claims()
    if not replace:
        if name in _FORMATS:
            raise InputError(f"a catalogue format {name!r} is registered already (endings "
                             f"{', '.join(_FORMATS[name].endings) or 'none'}); choose another `name`, or pass "
                             "`replace=True` to replace it", parameter=("name", "replace"))
        for other in _FORMATS.values():
            taken = [e for e in claims if e in other.claims()]
            if taken:
                raise InputError(f"`endings`: {taken[0]!r} is read by the catalogue format {other.name!r} already; "
                                 f"choose another ending, or pass `replace=True` to read it as {name!r}",
                                 parameter=("endings", "replace"))
    for key, other in list(_FORMATS.items()):
        if key != name:
            _FORMATS[key] = dataclasses.replace(other, endings=tuple(e for e in other.endings if e not in claims))
    _FORMATS[name] = new
    return new


def unregister_format(name):
    """Remove a registered format (its files are then no catalogues); :class:`InputError` if there is none."""
    if name not in _FORMATS:
        raise InputError(f"`name`: no catalogue format {name!r}; registered: {', '.join(_FORMATS)}", parameter="name")
    del _FORMATS[name]


def catalogue_formats():
    """The registered formats, in registration order (a tuple of :class:`CatalogueFormat`)."""
    return tuple(_FORMATS.values())


def find_format(path):
    """The :class:`CatalogueFormat` of a file from its name's ending, or ``None`` (not a catalogue file)."""
    name = os.path.basename(path).lower()
    found = [(len(e), f) for f in _FORMATS.values() for e in f.endings if name.endswith(e)]
    compression = next((c for c in COMPRESSIONS if name.endswith(c)), None)
    if not found and compression is not None:
        inner = name[: -len(compression)]
        found = [(len(e), f) for f in _FORMATS.values() if f.compressed for e in f.endings if inner.endswith(e)]
    return max(found, key=lambda item: item[0])[1] if found else None


def catalogue_format(path):
    """The name of a file's format from its name's ending (``"parquet"``, ``"hdf5"``, ``"text"``, ...), or ``None``."""
    found = find_format(path)
    return None if found is None else found.name


def format_for(path, format=None):
    """The format to read ``path`` with: ``format`` (a registered name or a :class:`CatalogueFormat`), else its
    ending's.

    Raises
    ------
    CatalogueError
        For a file name that no format claims, with :func:`accepted_endings`.
    InputError
        For a ``format`` name that is not registered.
    """
    if isinstance(format, CatalogueFormat):
        return format
    if format is not None:
        if format not in _FORMATS:
            raise InputError(f"`format`: no catalogue format {format!r}; registered: {', '.join(_FORMATS)}",
                             parameter="format")
        return _FORMATS[format]
    found = find_format(path)
    if found is None:
        raise CatalogueError(f"{path}: not a catalogue file name; accepted: {accepted_endings()}")
    return found


def accepted_endings():
    """The accepted file-name endings, for messages."""
    formats = _FORMATS.values()
    plain = [e for f in formats if not f.compressed for e in f.endings]
    packed = [f for f in formats if f.compressed and f.endings]
    listed = ", ".join(f"*{e}" for e in plain + [e for f in packed for e in f.endings])
    if not packed:
        return listed
    return (f"{listed}, and the {' and '.join(f.name for f in packed)} endings compressed "
            f"({', '.join(COMPRESSIONS)})")


register_format("parquet", PARQUET_SUFFIXES, read_parquet)
register_format("hdf5", HDF5_SUFFIXES, read_hdf5)
register_format("text", TEXT_SUFFIXES, read_text, compressed=True)
