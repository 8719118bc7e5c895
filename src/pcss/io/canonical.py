"""The canonical cloud tile: one row per point, fixed names and dtypes, metadata in the schema.

Every reader returns this shape and every writer accepts it, so nothing downstream knows which
file format a cloud came from. Columns (DESIGN.md, "Formats"):

- ``x, y, z`` float64, always present. float64 keeps millimetres at UTM magnitudes; where a
  registry gives an offset it is subtracted and recorded in the metadata (``offset``), so the
  original coordinate is ``x + offset[0]``.
- optional attributes with fixed dtypes (``OPTIONAL_COLUMNS``), ``label`` being the dataset's
  own class id and ``class`` the experiment's id after the class map (the ignore id for points
  the experiment does not use: they are kept, never silently dropped).
- any further numeric column (LAS extra bytes, PLY scalar fields) passes through unchanged.

Metadata is one JSON object under the schema key ``pcss``: dataset, source, unit, offset, crs,
class_names, ignore_class, points (the row count, checked on read). A table read from a file
carries what the file said, so ``metadata`` checks it as untrusted input
(``pcss.io.own_metadata``).
"""

from __future__ import annotations

import json
from typing import Any, Mapping

import numpy as np
import pyarrow as pa

from pcss.errors import CloudFormatError
from pcss.io.own_metadata import checked_metadata

COORDINATES = ("x", "y", "z")

OPTIONAL_COLUMNS: dict[str, pa.DataType] = {
    "intensity": pa.float32(),
    "red": pa.uint16(),
    "green": pa.uint16(),
    "blue": pa.uint16(),
    "return_number": pa.uint8(),
    "number_of_returns": pa.uint8(),
    "gps_time": pa.float64(),
    "scan_angle": pa.float32(),
    "label": pa.int32(),
    "class": pa.int32(),
    "instance": pa.int32(),
    "confidence": pa.float32(),
    "frame": pa.int32(),
    "ring": pa.int32(),
    "column": pa.int32(),
}

COLUMN_TYPES: dict[str, pa.DataType] = {**{c: pa.float64() for c in COORDINATES}, **OPTIONAL_COLUMNS}

METADATA_KEY = b"pcss"

# Default metadata fields; readers fill what they know, converters the rest.
DEFAULT_METADATA: dict[str, Any] = {
    "dataset": None,
    "source": None,
    "unit": "unknown",
    "offset": [0.0, 0.0, 0.0],
    "crs": None,
    "class_names": None,
    "ignore_class": None,
}


def arrow_array(values: Any, type: pa.DataType | None = None) -> pa.Array:
    """A numpy array as an Arrow array (``type``: cast to it first), the same as ``pa.array``.

    A one-dimensional numeric array in native byte order becomes an Arrow array over the same
    memory (copied first only if not contiguous), without going through ``pa.array``: that
    imports pandas on its first call in a process, when pandas is installed (0.23 s, measured
    with ``python -X importtime``, and more memory), which no pcss reader or writer needs.
    Anything else (booleans, other byte orders, objects) goes to ``pa.array``.
    """
    arr = np.asarray(values)
    if type is not None:
        arr = arr.astype(np.dtype(type.to_pandas_dtype()), copy=False)
    if arr.ndim == 1 and arr.dtype.kind in "iuf" and arr.dtype.isnative:
        arr = np.ascontiguousarray(arr)
        return pa.Array.from_buffers(pa.from_numpy_dtype(arr.dtype), arr.size,
                                     [None, pa.py_buffer(arr)])
    return pa.array(arr, type=type)


def numpy_values(column: pa.Array | pa.ChunkedArray) -> np.ndarray:
    """The values of an Arrow (chunked) array as numpy, as ``to_numpy(zero_copy_only=False)``.

    Numeric columns without nulls come straight from their buffers (a read-only view of a
    single chunk, as ``to_numpy`` gives): ``to_numpy`` imports pandas on its first call in a
    process (see ``arrow_array``). Anything else goes to ``to_numpy``.
    """
    kind = column.type
    if not (pa.types.is_integer(kind) or pa.types.is_floating(kind)) or column.null_count:
        return column.to_numpy(zero_copy_only=False)
    dtype = np.dtype(kind.to_pandas_dtype())
    chunks = column.chunks if isinstance(column, pa.ChunkedArray) else [column]
    parts = [np.frombuffer(c.buffers()[1], dtype, count=len(c), offset=c.offset * dtype.itemsize)
             for c in chunks if len(c)]
    if len(parts) == 1:
        return parts[0]
    return np.concatenate(parts) if parts else np.empty(0, dtype)


def make_table(columns: Mapping[str, Any], metadata: Mapping[str, Any] | None = None,
               source: Any = None) -> pa.Table:
    """Build a canonical table from arrays, casting known columns to their dtype.

    Raises CloudFormatError (naming `source`) for missing coordinates, columns of different
    lengths, non-numeric columns, values that do not fit the canonical dtype, or NaN/inf
    coordinates.
    """
    missing = [c for c in COORDINATES if c not in columns]
    if missing:
        raise CloudFormatError(source, f"missing coordinate column(s) {missing}")
    lengths = {name: len(values) for name, values in columns.items()}
    if len(set(lengths.values())) > 1:
        raise CloudFormatError(source, f"columns have different lengths: {lengths}")
    arrays, names = [], []
    for name, values in columns.items():
        arrays.append(_as_column(name, values, source))
        names.append(name)
    meta = {**DEFAULT_METADATA, **(metadata or {})}
    meta["points"] = int(next(iter(lengths.values()), 0))
    table = pa.Table.from_arrays(arrays, names=names)
    table = with_metadata(table, meta)
    validate(table, source)
    return table


def _as_column(name: str, values: Any, source: Any) -> pa.Array:
    if isinstance(values, (pa.Array, pa.ChunkedArray)):
        values = numpy_values(values)
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise CloudFormatError(source, f"column {name!r} is not one-dimensional (shape {arr.shape})")
    if arr.dtype.kind not in "biuf":
        raise CloudFormatError(source, f"column {name!r} is not numeric (dtype {arr.dtype})")
    target = COLUMN_TYPES.get(name)
    if target is None:
        return arrow_array(arr)
    np_target = np.dtype(target.to_pandas_dtype())
    if arr.dtype != np_target and np_target.kind in "iu":
        if arr.dtype.kind == "f" and arr.size and not np.all(np.isfinite(arr)):
            raise CloudFormatError(source, f"column {name!r} holds NaN or infinite values")
        if arr.dtype.kind == "f" and arr.size and not np.array_equal(arr, np.round(arr)):
            raise CloudFormatError(source, f"column {name!r} holds non-integer values")
        info = np.iinfo(np_target)
        if arr.size and (arr.min() < info.min or arr.max() > info.max):
            raise CloudFormatError(
                source, f"column {name!r} has values outside {np_target} ({arr.min()}..{arr.max()})")
    return arrow_array(arr.astype(np_target, copy=False), target)


def validate(table: pa.Table, source: Any = None) -> pa.Table:
    """Check a table against the canonical schema; return it unchanged or raise CloudFormatError."""
    names = table.column_names
    missing = [c for c in COORDINATES if c not in names]
    if missing:
        raise CloudFormatError(source, f"missing column(s) {missing}")
    if len(set(names)) != len(names):
        raise CloudFormatError(source, f"duplicate column names in {names}")
    blank = [i for i, n in enumerate(names) if not n.strip()]
    if blank:   # no command can name such a column, and LAS or PLY cannot store it
        raise CloudFormatError(source, f"column {blank[0]} (counting from 0) has an empty name")
    for name in names:
        actual = table.schema.field(name).type
        expected = COLUMN_TYPES.get(name)
        if expected is not None and actual != expected:
            raise CloudFormatError(source, f"column {name!r} has dtype {actual}, expected {expected}")
        if expected is None and not (pa.types.is_integer(actual) or pa.types.is_floating(actual)
                                     or pa.types.is_boolean(actual)):
            raise CloudFormatError(source, f"column {name!r} has non-numeric dtype {actual}")
        if table.column(name).null_count:
            raise CloudFormatError(source, f"column {name!r} has null values")
    check_coordinates([numpy_values(table.column(c)) for c in COORDINATES], source)
    meta = metadata(table, source)
    if "points" in meta and meta["points"] != table.num_rows:
        raise CloudFormatError(
            source, f"length mismatch: metadata says {meta['points']} points, table has {table.num_rows} rows")
    return table


def coordinates(table: pa.Table, intensity: bool = False) -> tuple[np.ndarray, np.ndarray | None,
                                                                   dict[str, Any]]:
    """x, y, z as one (N, 3) float64 array, the intensities (if asked for and present, else
    None) and the metadata of a canonical table."""
    values = numpy_values(table.column("intensity")) if intensity and "intensity" in table.column_names else None
    return np.column_stack([numpy_values(table.column(c)) for c in COORDINATES]), values, metadata(table)


def check_coordinates(xyz, source: Any = None) -> None:
    """CloudFormatError naming ``source`` if the x, y or z values hold NaN or infinities."""
    for c, values in zip(COORDINATES, xyz):
        if values.size and not np.all(np.isfinite(values)):
            bad = int(np.count_nonzero(~np.isfinite(values)))
            raise CloudFormatError(source, f"{bad} point(s) have NaN or infinite {c} coordinates")


def metadata(table: pa.Table, source: Any = None) -> dict[str, Any]:
    """The table's pcss metadata (an empty dict when it has none), checked: CloudFormatError
    naming ``source`` (the file the table was read from) and the key when it is not pcss's
    metadata (not a JSON object, too deep or large, a known key of the wrong type)."""
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    return checked_metadata(raw, source) if raw else {}


def with_metadata(table: pa.Table, meta: Mapping[str, Any]) -> pa.Table:
    """Return `table` with its pcss metadata replaced by `meta` (points kept in step with rows)."""
    return table.replace_schema_metadata(schema_with_metadata(table.schema, meta, table.num_rows).metadata)


def schema_with_metadata(schema: pa.Schema, meta: Mapping[str, Any], rows: int) -> pa.Schema:
    """``schema`` with the pcss metadata ``meta``, as ``with_metadata`` gives it to a table of
    ``rows`` rows (a table written in parts: ``pcss.io.parquet.write_feature_batches``)."""
    meta = {**meta, "points": rows}
    other = {k: v for k, v in (schema.metadata or {}).items() if k != METADATA_KEY}
    return schema.with_metadata({**other, METADATA_KEY: json.dumps(meta, sort_keys=True).encode()})


def update_metadata(table: pa.Table, **changes: Any) -> pa.Table:
    """Return `table` with some metadata fields changed."""
    return with_metadata(table, {**metadata(table), **changes})


def concat(tables: list[pa.Table]) -> pa.Table:
    """Concatenate canonical tables with the same columns; metadata from the first."""
    if not tables:
        raise ValueError("concat needs at least one table")
    meta = metadata(tables[0])
    plain = [t.replace_schema_metadata(None) for t in tables]
    return with_metadata(pa.concat_tables(plain), meta)
