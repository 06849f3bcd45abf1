"""HDF5 catalogues (needs h5py; without it, :class:`~memforecast.errors.MissingDependencyError`).

One table: a compound dataset (the LDC's catalogue layout) or a group of 1-D column datasets;
``table=PATH`` in the column map chooses among several.  pandas' ``to_hdf`` frames are tables too:
its default 'fixed' format (column names in ``block{i}_items``) and ``format="table",
data_columns=True``; the plain 'table' format, whose names only PyTables can read, is refused with
the fix.  :func:`read_hdf5` is the format's reader in the registry
(:mod:`~memforecast.population.catalogs.registry`).
"""

from __future__ import annotations

import numpy as np

from memforecast.errors import CatalogueError, MissingDependencyError

from .columns import RawColumns, column_sources, used_columns

#: File-name endings of HDF5 catalogues.
HDF5_SUFFIXES = (".h5", ".hdf5")


def _text(value):
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


#: Rows of an HDF5 column read at once: the reader holds the columns it returns and one slice of a column.
HDF5_BLOCK_ROWS = 1 << 18


class _Column:
    """One column of an HDF5 table, not read yet: its ``dtype`` and ``shape`` (as the whole column read at once
    would have them) and :meth:`read` of rows ``start .. stop - 1``, which reads only those rows from the file."""

    def __init__(self, dtype, shape, read=None):
        self.dtype, self.shape, self._read = np.dtype(dtype), tuple(shape), read

    @property
    def ndim(self):
        return len(self.shape)

    def read(self, start, stop):
        return self._read(start, stop)


def _dataset_column(dataset, field=None):
    """A 1-D dataset, or one field of a compound dataset, as a :class:`_Column` (a field of a sub-array type has
    the sub-array's dimensions too, as h5py reads it)."""
    if field is None:
        return _Column(dataset.dtype, dataset.shape, lambda a, b: dataset[a:b])
    kind = dataset.dtype[field]
    return _Column(kind.base, dataset.shape + kind.shape, lambda a, b: dataset.fields(field)[a:b])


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
            by_row = bool(int(values.attrs.get("transposed", 1)))  # rows x columns as stored
            rows, width = values.shape if by_row else values.shape[::-1]
            if width != len(names):
                continue
            for j, name in enumerate(names):
                read = ((lambda a, b, j=j, v=values: v[a:b, j]) if by_row else (lambda a, b, j=j, v=values: v[j, a:b]))
                columns[name] = _Column(values.dtype, (rows,), read)
        else:
            columns.update({name: _Column(object, (0,)) for name in names})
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
                found["/" + name] = {field: _dataset_column(obj, field) for field in obj.dtype.names}
            return
        kind = _text(obj.attrs.get("pandas_type", "")) if isinstance(obj, h5py.Group) else ""
        if kind:
            pandas_groups.append(name)
            if kind == "frame":
                found["/" + name if name else "/"] = _pandas_fixed_frame(obj, h5py)
            return
        if isinstance(obj, h5py.Dataset) and obj.dtype.names:
            found["/" + name] = {field: _dataset_column(obj, field) for field in obj.dtype.names}
        elif isinstance(obj, h5py.Group):
            children = {key: item for key, item in obj.items() if isinstance(item, h5py.Dataset) and item.ndim == 1
                        and not item.dtype.names}
            if len(children) >= 3 and len({item.shape[0] for item in children.values()}) == 1:
                found["/" + name if name else "/"] = {key: _dataset_column(item) for key, item in children.items()}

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
        handle = h5py.File(path, "r")
    except OSError as error:
        raise CatalogueError(f"{path}: not a readable HDF5 file ({error})") from None
    with handle:
        try:
            tables = _hdf5_tables(handle, h5py)
        except OSError as error:
            raise CatalogueError(f"{path}: not a readable HDF5 file ({error})") from None
        return _read_table(path, tables, columns)


def _read_table(path, tables, columns):
    """The used columns of the file's table (:func:`read_hdf5_columns`), each read :data:`HDF5_BLOCK_ROWS` rows at
    a time into its float array."""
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
        sources = column_sources(names, len(names), columns, path)
        used = used_columns(sources, path, names)
    except CatalogueError as error:
        if any(name.startswith("values_block_") for name in names):
            raise CatalogueError(f"{path}: no column names: the table has {names}; {PANDAS_TABLE_FIX}") from None
        raise
    raw = RawColumns(labels={name: sources[name][1] for name in used})
    for name in used:
        label = sources[name][1]
        column = table[label]
        if column.ndim != 1 or column.dtype.kind not in "iuf":
            raise CatalogueError(f"{path}: column {label!r} (used as {name}) has type {column.dtype} and shape "
                                 f"{column.shape}, not one number per event")
        values = np.empty(column.shape[0])
        try:
            for start in range(0, values.size, HDF5_BLOCK_ROWS):
                stop = min(start + HDF5_BLOCK_ROWS, values.size)
                values[start:stop] = column.read(start, stop)
        except OSError as error:
            raise CatalogueError(f"{path}: not a readable HDF5 file ({error})") from None
        raw[name] = values
    return raw


def read_hdf5(path, columns=None):
    """The HDF5 format's reader in the registry (the contract of
    :func:`~memforecast.population.catalogs.registry.register_format`)."""
    return read_hdf5_columns(path, columns), {}, None
