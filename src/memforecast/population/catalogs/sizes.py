"""How many events a catalogue holds, known before reading them: what a run that will not fit is refused with.

:func:`catalogue_sizes` walks the same directories as :func:`~memforecast.population.catalogs.load_models`
(the same errors for a root or model directory that is not one) and counts each file's rows from what
costs nothing to read:

==========  ==========================================================================================
format      rows
==========  ==========================================================================================
Parquet     the footer's row count (exact)
HDF5        the length of the table's first column (the dataset's shape; exact)
text        the file's size over the mean bytes per line of its first :data:`SAMPLE_BYTES` (a
            compressed file: its size times the compression ratio of that sample); an estimate
other       a format of one's own: the file's size over :data:`BINARY_BYTES_PER_ROW`; an estimate
==========  ==========================================================================================

A file these cannot count (damaged, unreadable) is counted by its size as a format of one's own: reading
it will say what is wrong with it.
"""

from __future__ import annotations

import bz2
import lzma
import os
import zlib
from dataclasses import dataclass, field

import numpy as np

from .model import catalog_layout, catalogue_files
from .registry import find_format

#: Bytes of a text file sampled for its mean line length (and, compressed, for its compression ratio).
SAMPLE_BYTES = 1 << 20
#: Bytes per row assumed for a file whose rows are not counted from its metadata (five float64 columns).
BINARY_BYTES_PER_ROW = 40


@dataclass
class CatalogueSize:
    """A population model's size before its events are read (:func:`catalogue_sizes`).

    Attributes
    ----------
    name, directory : str
    rows : ndarray of int
        Rows of each file (in file-name order, as :func:`~memforecast.population.catalogs.read_model` reads them).
    exact : ndarray of bool
        Whether each file's count is exact (Parquet, HDF5) or estimated (text, formats of one's own).
    paths : list of str
        The files.
    """

    name: str
    directory: str
    rows: np.ndarray
    exact: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    paths: list = field(default_factory=list)

    @property
    def n_files(self):
        return int(self.rows.size)

    @property
    def n_read(self):
        """Rows of every file (as ``PopulationModel.n_read`` after the read)."""
        return int(self.rows.sum())


def catalogue_bytes(root, names=None):
    """Bytes of the catalogue files under ``root`` (of the models ``names``): a count of nothing but ``stat``."""
    directories, _ = catalog_layout(root)
    keep = set(names or ())
    return sum(os.path.getsize(path) for d in directories
               if not keep or os.path.basename(os.path.normpath(d)) in keep for path in catalogue_files(d))


def catalogue_sizes(root, names=None, columns=None):
    """The size of each model under ``root`` (as :func:`~memforecast.population.catalogs.load_models` would read
    them), from the files' metadata and sizes only: no event is read.

    Parameters
    ----------
    root : str
        A model directory, or a directory of model directories.
    names : list of str, optional
        Models to keep (default: all); a name that is not a model is left to the read, which names it.
    columns : dict, optional
        The column map (its ``table=PATH`` picks an HDF5 file's table).

    Returns
    -------
    list of CatalogueSize
    """
    directories, _ = catalog_layout(root)
    found = {os.path.basename(os.path.normpath(d)): d for d in directories}
    if names:
        directories = [found[n] for n in names if n in found]
    sizes = []
    for directory in directories:
        paths = catalogue_files(directory)
        counted = [file_rows(path, columns) for path in paths]
        sizes.append(CatalogueSize(name=os.path.basename(os.path.normpath(directory)), directory=directory,
                                   rows=np.array([n for n, _ in counted], dtype=np.int64),
                                   exact=np.array([e for _, e in counted], dtype=bool), paths=list(paths)))
    return sizes


def file_rows(path, columns=None):
    """``(rows, exact)`` of one catalogue file, from its metadata or its size (module docstring)."""
    name = find_format(path).name
    try:
        if name == "parquet":
            import pyarrow.parquet as pq

            return int(pq.ParquetFile(path).metadata.num_rows), True
        if name == "hdf5":
            rows = _hdf5_rows(path, columns)
            if rows is not None:
                return rows, True
        elif name == "text":
            return _text_rows(path), False
    except Exception:  # a damaged file: its read says what is wrong
        pass
    return -(-os.path.getsize(path) // BINARY_BYTES_PER_ROW), False


def _hdf5_rows(path, columns):
    """Rows of an HDF5 file's table (the one its column map's ``table=`` or its only table), or None."""
    import h5py

    from .hdf5 import _hdf5_tables

    with h5py.File(path, "r") as handle:
        tables = _hdf5_tables(handle, h5py)
        wanted = (columns or {}).get("table")
        key = ("/" + wanted.strip("/") if wanted.strip("/") else "/") if wanted is not None else None
        table = tables.get(key) if key is not None else (next(iter(tables.values())) if len(tables) == 1 else None)
        shapes = [column.shape[0] for column in (table or {}).values() if column.ndim >= 1 and column.shape[0]]
        return max(shapes) if shapes else (0 if table is not None else None)


#: Incremental decompressors of the compressions text catalogues may have (file-name ending -> factory).
_DECOMPRESSORS = {".gz": lambda: zlib.decompressobj(wbits=47), ".bz2": bz2.BZ2Decompressor,
                  ".xz": lzma.LZMADecompressor}


def _text_rows(path):
    """A text file's rows: its (uncompressed) size over the mean line of its first :data:`SAMPLE_BYTES`."""
    size = os.path.getsize(path)
    with open(path, "rb") as handle:
        head = handle.read(SAMPLE_BYTES)
    factory = next((f for ending, f in _DECOMPRESSORS.items() if path.lower().endswith(ending)), None)
    if factory is not None:
        sample = factory().decompress(head)
        size = size * len(sample) / max(len(head), 1)  # the compression ratio of the sample
    else:
        sample = head
    lines = sample.count(b"\n") or sample.count(b"\r")
    if not lines:
        return 1 if sample.strip() else 0
    return int(round(size * lines / len(sample)))
