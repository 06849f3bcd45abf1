"""Population models: directories of 1-year catalogue files, read and validated file by file.

:func:`read_catalogue` reads one file with the format its name's ending picks
(:mod:`~memforecast.population.catalogs.registry`) and validates its events
(:func:`~memforecast.population.catalogs.events.validate_events`); :func:`read_model` reads a model
directory on a few threads, in file order.

Directories (:func:`catalogue_files`, :func:`catalog_layout`): every entry is read, is a model, or
is named with the reason it was not read.  In a model directory, documentation (``README*``,
``LICENSE*``, ``*.md``, ``*.rst``) and hidden entries (``.DS_Store``, ``.ipynb_checkpoints/``) are
passed over and listed in ``PopulationModel.skipped``; any other file and any sub-directory is
refused by name.  Under a root of models (a directory without files of its own to read), each
sub-directory holding files is a model; the root's documentation, hidden entries, empty
directories, directories holding only documentation and directories holding only directories
(a model nested one level too deep) are listed in ``ModelList.skipped``.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field

import numpy as np

from memforecast.errors import CatalogueError
from memforecast.runtime.provenance import file_checksum

from .columns import mass_frame, unit_options
from .events import validate_events
from .registry import accepted_endings, catalogue_format, find_format, format_for

#: Files in a model directory that are documentation, not catalogues (passed over, and listed).
DOCUMENTATION_PREFIXES = ("readme", "license", "changelog")
DOCUMENTATION_SUFFIXES = (".md", ".rst")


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
        ``{reason: count}`` of rows dropped by validation (:data:`~memforecast.population.catalogs.events.DROP_REASONS`).
    swapped : int
        Rows whose ``m1 < m2`` were swapped (with their spins).
    meta : dict
        Generator metadata (Parquet files written by :mod:`memforecast.population.catalogs.synthetic`).
    checksum : str
        SHA-256 of the file's bytes.
    spins : dict, optional
        The spins' in-plane magnitudes and azimuths and their magnitudes
        (:func:`~memforecast.population.catalogs.spins.in_plane_spins`), for files that say more than the z
        spins; None for z spins (the precession study's ``tilts="catalogue"``).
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
    spins: dict | None = None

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
    years: list
    synthetic: bool = False
    meta: dict = field(default_factory=dict)
    skipped: dict = field(default_factory=dict)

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


def is_documentation(name):
    """True for files of a model directory that document it (README, LICENSE, ``*.md``, ``*.rst``)."""
    lower = name.lower()
    return lower.startswith(DOCUMENTATION_PREFIXES) or lower.endswith(DOCUMENTATION_SUFFIXES)


def read_catalogue(path, columns=None, strict=False, format=None):
    """Read and validate one 1-year catalogue file (format from its name ending).

    Parameters
    ----------
    path : str
    columns : dict, optional
        Column map (see :func:`~memforecast.population.catalogs.columns.parse_column_map`; its ``frame``
        entry applies to every format).
    strict : bool
        Raise :class:`~memforecast.errors.CatalogueError` at the first faulty event of a file (its line and
        every check it fails) instead of dropping and counting the faulty events.
    format : str or CatalogueFormat, optional
        A registered format (:func:`~memforecast.population.catalogs.registry.catalogue_formats`) to read
        the file with, whatever its name; default: the format of its name's ending.

    Returns
    -------
    Catalogue
    """
    if not os.path.isfile(path):
        raise CatalogueError(f"{path}: no such catalogue file")
    raw, meta, lines = format_for(path, format).read(path, columns)
    kept, dropped, swapped = validate_events(raw, path, strict=strict, lines=lines, frame=mass_frame(columns),
                                             units=unit_options(columns))
    return Catalogue(path=path, n_read=len(raw["z"]), dropped=dropped, swapped=swapped, meta=meta,
                     checksum=file_checksum(path), **kept)


#: Why an entry under a catalogue directory is not read (values of ``PopulationModel.skipped``).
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
    are passed over (and named in ``PopulationModel.skipped``); any other file, and any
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


def _read_file(item, columns, strict):
    """:func:`read_catalogue` of ``(path, format)``: the format found in this process, so that an executor's
    other processes read a format registered here."""
    path, chosen = item
    return read_catalogue(path, columns=columns, strict=strict, format=chosen)


def _read_each(files, columns, strict, executor=None):
    """:func:`read_catalogue` of each file, in order, several at a time (default: :data:`READ_THREADS`
    threads, or ``executor``); the first failing file's error is raised."""
    from ...runtime.executors import ThreadExecutor, as_executor

    items = [(path, find_format(path)) for path in files]
    if executor is None:
        if len(files) < 2:
            return [_read_file(item, columns, strict) for item in items]
        executor = ThreadExecutor(min(READ_THREADS, len(files)), name="memforecast-read")
    return as_executor(executor).map(functools.partial(_read_file, columns=columns, strict=strict), items)


def read_model(directory, columns=None, strict=False, name=None, executor=None):
    """Read a population model: every 1-year file in ``directory`` (see :func:`catalogue_files`).

    Parameters
    ----------
    directory : str
    columns : dict, optional
        Column map (see :func:`~memforecast.population.catalogs.columns.parse_column_map`).
    strict : bool
        Raise :class:`~memforecast.errors.CatalogueError` at the first faulty event of a file (its line and
        every check it fails) instead of dropping and counting the faulty events.
    name : str, optional
        Model name (default: the directory's name).
    executor : object with a ``.map``, optional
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


class ModelList(list):
    """The models read from a catalogue root (:func:`memforecast.population.catalogs.load_models`), a list.

    Attributes
    ----------
    root : str
    skipped : dict
        ``{name: reason}`` of the root's entries that are neither models nor read (documentation,
        hidden entries, directories without files); empty when the root is itself a model.
    """

    def __init__(self, models=(), root="", skipped=None):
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
