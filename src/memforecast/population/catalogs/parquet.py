"""Parquet catalogues in our schema (:data:`~memforecast.population.catalogs.parquet.PARQUET_COLUMNS`), as the synthetic presets are written.

``z``, source-frame ``m1``, ``m2`` [Msun], aligned spins ``chi1z``, ``chi2z``; generator metadata
under :data:`CATALOGUE_META_KEY`.  Each column used is checked by type (integer or floating point)
before it is read.  :func:`read_parquet` is the format's reader in the registry
(:mod:`~memforecast.population.catalogs.registry`).
"""

from __future__ import annotations

import json

import numpy as np

from memforecast.errors import CatalogueError

from .columns import RawColumns, column_sources, used_columns

#: Columns of our Parquet catalogue schema (source-frame masses in Msun).
PARQUET_COLUMNS = ("z", "m1", "m2", "chi1z", "chi2z")
#: Parquet schema-metadata key holding the generator's JSON record.
CATALOGUE_META_KEY = b"memforecast.catalogue"
#: Rows of a Parquet catalogue converted at once (one row batch of the used columns is held besides their arrays).
PARQUET_BATCH_ROWS = 1 << 18
#: File-name endings of Parquet catalogues.
PARQUET_SUFFIXES = (".parquet", ".pq")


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
        Column map renaming the file's columns (:func:`~memforecast.population.catalogs.columns.parse_column_map`).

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
    sources = column_sources(names, len(names), columns, path)
    used = used_columns(sources, path, names)
    for name in used:
        index, label = sources[name]
        kind = schema.field(index).type
        if not (pa.types.is_integer(kind) or pa.types.is_floating(kind) or pa.types.is_null(kind)):
            raise CatalogueError(f"{path}: column {label!r} (used as {name}) has type {kind}, not numbers; "
                                 "store one integer or floating-point value per event (vector spins as "
                                 "chi1x chi1y chi1z)")
    n_rows = parquet_file.metadata.num_rows
    labels = sorted({sources[name][1] for name in used})
    values = {label: np.empty(n_rows) for label in labels}
    start = 0
    try:
        # a row batch at a time, each column's values converted into its float array (the file's columns are
        # never all in memory twice)
        for batch in parquet_file.iter_batches(batch_size=PARQUET_BATCH_ROWS, columns=labels, use_threads=True):
            stop = start + batch.num_rows
            for label in labels:
                column = batch.column(label)
                values[label][start:stop] = (np.nan if pa.types.is_null(column.type)
                                             else column.to_numpy(zero_copy_only=False))
            start = stop
    except Exception as error:
        raise CatalogueError(f"{path}: not a readable Parquet file ({error})") from None
    finally:
        pa.default_memory_pool().release_unused()  # Arrow's allocator keeps the batches' pages otherwise
    if start != n_rows:
        raise CatalogueError(f"{path}: not a readable Parquet file (its footer says {n_rows} rows, its row groups "
                             f"hold {start})")
    meta = {}
    schema_meta = schema.metadata or {}
    if CATALOGUE_META_KEY in schema_meta:
        meta = _generator_metadata(path, schema_meta[CATALOGUE_META_KEY])
    raw = RawColumns(labels={name: sources[name][1] for name in used})
    taken = set()
    for name in used:
        label = sources[name][1]
        raw[name] = values[label] if label not in taken else values[label].copy()  # one array per column used
        taken.add(label)
    return raw, meta


def read_parquet(path, columns=None):
    """The Parquet format's reader in the registry (the contract of
    :func:`~memforecast.population.catalogs.registry.register_format`)."""
    raw, meta = read_parquet_columns(path, columns)
    return raw, meta, None
