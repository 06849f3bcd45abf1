"""Parquet layout of an SNR grid, its metadata, and the checks made on loading.

A grid file is one Parquet table, one row per (q, chi1z, chi2z, mass) node:

============  ===========================  =========================================
column        type                         content
============  ===========================  =========================================
q             float64                      mass ratio m1/m2
chi1z, chi2z  float64                      aligned spins
log10_mass    float64                      log10 of the detector-frame total mass [Msun]
log_norm      fixed_size_list<float64>     ln N_j: power of each mode j at d_L = 1 Mpc
gram_ae       fixed_size_list<float32>     packed Hermitian A/E Gram matrix, Q_ab / sqrt(N_a N_b)
gram_t        fixed_size_list<float32>     same for T
============  ===========================  =========================================

The schema metadata holds ``memforecast.meta`` (JSON: format and version,
package version and git commit, waveform model and version, modes, memory
terms, noise model, band, segment, axes and units, build arguments, layout,
the data checksum) and ``memforecast.aux`` (the sky and rotation tables,
serialised deterministically).  The checksum is the SHA-256 of the data
columns and the auxiliary tables in a fixed order: it depends on the
content only, so grids built by different executors compare equal.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os

import numpy as np
from memforecast.errors import GridFileError, InputError  # noqa: F401 (GridFileError: re-exported)

FORMAT = "memforecast-snr-grid"
FORMAT_VERSION = 1
#: Revision of the build code's numbers: raised whenever a change of the code makes a grid built from the
#: same configuration hold other numbers, so that cached grids of an older revision read as stale.
#: 1: before the odd-m orbital branch was fixed by the post-Newtonian signs (docs/conventions.md §4);
#: 2: since (files of revision 2 written before the key existed carry ``normalised_by``, which came with it).
BUILD_REVISION = 2
META_KEY = b"memforecast.meta"
AUX_KEY = b"memforecast.aux"
DATA_COLUMNS = ("q", "chi1z", "chi2z", "log10_mass", "log_norm", "gram_ae", "gram_t")


#: Mantissa bits of a float32 (a table stored with this many keeps every value as computed).
FLOAT32_MANTISSA_BITS = 23


def check_mantissa_bits(bits):
    """``bits`` as an int if a float32 can keep that many mantissa bits (1 to 23), else a named :class:`InputError`."""
    bits = int(bits)
    if not 1 <= bits <= FLOAT32_MANTISSA_BITS:
        raise InputError(f"`gram_mantissa_bits={bits}`: a float32 has 1 to {FLOAT32_MANTISSA_BITS} mantissa bits",
                         parameter="gram_mantissa_bits")
    return bits


def round_mantissa(values, bits):
    """float32 values rounded to ``bits`` mantissa bits (to nearest, ties away from zero), as float32.

    The Gram tables are stored this way (``GridConfig.gram_mantissa_bits``): the dropped low bits
    are zeros, which the byte-stream-split encoding and zstd store in almost nothing, while the
    exponent keeps the full float32 range (float16 does not: its small entries underflow).  A value
    moves by at most ``2**-(bits + 1)`` of itself; integer arithmetic on the bit patterns, so every
    machine rounds alike.  ``bits = 23`` returns the values unchanged.

    Parameters
    ----------
    values : array_like of float32
    bits : int
        Mantissa bits kept, 1 to 23.

    Returns
    -------
    ndarray of float32
    """
    values = np.ascontiguousarray(values, dtype=np.float32)
    bits = check_mantissa_bits(bits)
    if bits == FLOAT32_MANTISSA_BITS:
        return values
    drop = FLOAT32_MANTISSA_BITS - bits
    pattern = values.view(np.uint32)
    finite = np.isfinite(values)
    # adding half of the dropped range carries into the kept bits (and the exponent) when the
    # dropped bits are at least half: round to nearest on the magnitude, the sign bit untouched
    rounded = (pattern + np.uint32(1 << (drop - 1))) & np.uint32((0xFFFFFFFF << drop) & 0xFFFFFFFF)
    return np.where(finite, rounded, pattern).view(np.float32)


def encode_arrays(arrays):
    """Deterministic text encoding of named arrays (JSON header + base64 bytes)."""
    header = []
    chunks = []
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        header.append({"name": name, "dtype": a.dtype.str, "shape": list(a.shape)})
        chunks.append(a.tobytes())
    payload = {"arrays": header, "data": base64.b64encode(b"".join(chunks)).decode("ascii")}
    return json.dumps(payload, sort_keys=True).encode()


def decode_arrays(blob):
    """Inverse of :func:`encode_arrays`."""
    payload = json.loads(blob)
    data = base64.b64decode(payload["data"])
    out = {}
    offset = 0
    for item in payload["arrays"]:
        dtype = np.dtype(item["dtype"])
        count = int(np.prod(item["shape"])) if item["shape"] else 1
        size = count * dtype.itemsize
        out[item["name"]] = np.frombuffer(data, dtype=dtype, count=count, offset=offset).reshape(item["shape"])
        offset += size
    return out


def data_checksum(columns, aux_blob):
    """SHA-256 of the data columns (fixed order, fixed dtypes) and the auxiliary tables."""
    digest = hashlib.sha256()
    for name in DATA_COLUMNS:
        digest.update(name.encode())
        digest.update(memoryview(np.ascontiguousarray(columns[name])).cast("B"))  # the bytes, not a copy
    digest.update(aux_blob)
    return digest.hexdigest()


def to_arrow(columns):
    """Arrow table of the data columns."""
    import pyarrow as pa

    fields = []
    for name in ("q", "chi1z", "chi2z", "log10_mass"):
        fields.append(pa.array(np.asarray(columns[name], dtype=np.float64)))
    for name, dtype in (("log_norm", np.float64), ("gram_ae", np.float32), ("gram_t", np.float32)):
        values = np.ascontiguousarray(columns[name], dtype=dtype)
        fields.append(pa.FixedSizeListArray.from_arrays(pa.array(values.ravel()), values.shape[1]))
    return pa.Table.from_arrays(fields, names=list(DATA_COLUMNS))


#: Rows of a grid file decoded at once by :func:`read_grid` (each batch's Arrow buffers are dropped before the next).
READ_BATCH_ROWS = 4096


def _read_columns(parquet_file):
    """The data columns of a grid file, as :func:`from_arrow` gives them, decoded a batch of rows at a time into
    their arrays: peak memory is the arrays and one batch, not the whole Arrow table beside them."""
    import pyarrow as pa

    n = parquet_file.metadata.num_rows
    schema = parquet_file.schema_arrow
    out = {}
    for name in ("q", "chi1z", "chi2z", "log10_mass"):
        out[name] = parquet_file.read(columns=[name]).column(name).combine_chunks().to_numpy().astype(np.float64)
    for name, dtype in (("log_norm", np.float64), ("gram_ae", np.float32), ("gram_t", np.float32)):
        width = schema.field(name).type.list_size
        values, row = np.empty((n, width), dtype=dtype), 0
        for batch in parquet_file.iter_batches(batch_size=READ_BATCH_ROWS, columns=[name], use_threads=False):
            rows = batch.num_rows
            values[row:row + rows] = batch.column(0).flatten().to_numpy().reshape(rows, width)
            row += rows
        if row != n:
            raise ValueError(f"column {name} has {row} rows, the file {n}")
        out[name] = values
    pa.default_memory_pool().release_unused()  # the batches' buffers back to the system
    return out


def from_arrow(table):
    """Data columns as numpy arrays from an Arrow table."""
    out = {}
    for name in ("q", "chi1z", "chi2z", "log10_mass"):  # (combined first: ChunkedArray.to_numpy imports pandas)
        out[name] = table.column(name).combine_chunks().to_numpy().astype(np.float64)
    for name, dtype in (("log_norm", np.float64), ("gram_ae", np.float32), ("gram_t", np.float32)):
        column = table.column(name).combine_chunks()
        width = column.type.list_size
        out[name] = column.flatten().to_numpy().astype(dtype).reshape(-1, width)
    return out


def write_grid(path, columns, aux, meta):
    """Write a grid file atomically (temporary file, then rename).

    Returns
    -------
    str
        The data checksum stored in the metadata.
    """
    aux_blob = encode_arrays(aux)
    meta = dict(meta)
    meta["format"] = FORMAT
    meta["format_version"] = FORMAT_VERSION
    meta["data_checksum"] = data_checksum(columns, aux_blob)
    table = to_arrow(columns)
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta, sort_keys=True).encode(), AUX_KEY: aux_blob})
    _write_table(table, path)
    return meta["data_checksum"]


def _write_table(table, path, check=None):
    """Write an Arrow table as a grid file atomically: a temporary file beside ``path``, then a rename.

    ``check(tmp)``, if given, runs on the temporary file before the rename (an error leaves ``path`` as it was).
    """
    import pyarrow.parquet as pq

    tmp = f"{path}.tmp-{os.getpid()}"
    try:
        # byte-stream-split floats (no dictionary), then zstd: the tables' bytes compress by ~20 %
        # (80.6 -> 64.5 MB for a 23562-row grid); the encoding is the file's, not the content's, so
        # the data checksum does not depend on it, and every pyarrow >= 12 reads it
        pq.write_table(table, tmp, compression="zstd", row_group_size=4096, use_dictionary=False,
                       use_byte_stream_split=True)
        if check is not None:
            check(tmp)
        os.replace(tmp, path)
    except BaseException:  # an error or an interruption: no half-written file is left
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


#: Metadata keys that describe the data themselves: :func:`rewrite_metadata` never changes them.
DATA_KEYS = ("format", "format_version", "data_checksum")


def rewrite_metadata(path, updates, expected_checksum=None):
    """Set top-level keys of a grid file's metadata (e.g. ``accuracy``), keeping its data and its checksum.

    The file is read and verified (:func:`read_grid`), its table is written again with the same
    columns, auxiliary tables and other metadata, checked (same data checksum) and renamed over the
    original, so a reader sees the old file or the new one, never a mixture.

    Parameters
    ----------
    path : str
    updates : dict
        Top-level metadata keys and their (JSON-serialisable) values; not those of :data:`DATA_KEYS`.
    expected_checksum : str, optional
        Refuse the rewrite unless the file holds data of this checksum (what ``updates`` were computed from).

    Returns
    -------
    dict
        The new metadata.

    Raises
    ------
    GridFileError
        If the file is not a valid grid, holds other data than ``expected_checksum``, or cannot be written.
    InputError
        For an update of a key of :data:`DATA_KEYS`.
    """
    import pyarrow.parquet as pq

    changed = sorted(set(updates) & set(DATA_KEYS))
    if changed:
        raise InputError(f"the grid metadata keys {changed} describe its data and are not rewritten")
    _, _, meta = read_grid(path)  # verified: a damaged file is refused, not given new metadata
    checksum = meta["data_checksum"]
    if expected_checksum is not None and expected_checksum != checksum:
        raise GridFileError(f"{path!r} holds data of checksum {checksum[:12]}, not the {expected_checksum[:12]} the "
                            "new metadata describe (the file changed meanwhile): measure it again")
    table = pq.ParquetFile(path, pre_buffer=True).read()
    metadata = dict(table.schema.metadata)
    meta = {**meta, **updates}
    metadata[META_KEY] = json.dumps(meta, sort_keys=True).encode()

    def same_data(tmp):
        if read_grid(tmp)[2]["data_checksum"] != checksum:  # pragma: no cover - the columns are copied as read
            raise GridFileError(f"rewriting the metadata of {path!r} would change its data checksum")

    try:
        _write_table(table.replace_schema_metadata(metadata), path, check=same_data)
    except OSError as error:
        raise GridFileError(f"cannot rewrite {path!r} ({error}); copy the grid somewhere writable and give the "
                            "copy's path") from error
    return meta


def read_grid(path):
    """Read and verify a grid file.

    Returns
    -------
    columns, aux, meta

    Raises
    ------
    GridFileError
        If the file is not a readable Parquet file, is not a memforecast grid,
        has a format version this package cannot read, or fails its checksum.
    """
    import pyarrow.parquet as pq

    if not os.path.isfile(path):
        raise GridFileError(f"no grid file at {path!r}")
    try:
        parquet_file = pq.ParquetFile(path)  # (read_table would import pandas)
        schema = parquet_file.schema_arrow
    except Exception as error:  # pyarrow raises several types for broken files
        raise GridFileError(
            f"{path!r} is not a readable Parquet file ({error}); it may be truncated or corrupt: rebuild it with "
            "`memforecast build-grid` or restore it from the repository"
        ) from error
    metadata = schema.metadata or {}
    if META_KEY not in metadata or AUX_KEY not in metadata:
        raise GridFileError(f"{path!r} is a Parquet file but not a memforecast SNR grid (no memforecast metadata)")
    meta = json.loads(metadata[META_KEY])
    if meta.get("format") != FORMAT:
        raise GridFileError(f"{path!r} has format {meta.get('format')!r}, not {FORMAT!r}")
    version = meta.get("format_version")
    if version != FORMAT_VERSION:
        raise GridFileError(
            f"{path!r} has grid format version {version!r}; this memforecast reads version {FORMAT_VERSION}: "
            "rebuild the grid with this version or install the memforecast that wrote it"
        )
    aux_blob = metadata[AUX_KEY]
    try:
        columns = _read_columns(parquet_file)
        aux = decode_arrays(aux_blob)
    except Exception as error:
        raise GridFileError(f"{path!r}: grid columns or tables cannot be decoded ({error})") from error
    checksum = data_checksum(columns, aux_blob)
    if checksum != meta.get("data_checksum"):
        raise GridFileError(
            f"{path!r} fails its data checksum (stored {meta.get('data_checksum')}, computed {checksum}): the file "
            "was modified or damaged; rebuild it or restore it from the repository"
        )
    return columns, aux, meta


def build_revision(meta):
    """The build-code revision (:data:`BUILD_REVISION`) a grid file's numbers come from.

    Files written before the key existed are revision 2 if they carry ``normalised_by`` (it came with
    revision 2's branch fix), else revision 1.
    """
    if "build_revision" in meta:
        return int(meta["build_revision"])
    return 2 if "normalised_by" in meta else 1

