"""Canonical tiles as Parquet files: the one reader/writer every stage uses."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pcss.errors import CloudFormatError
from pcss.io import write_errors
from pcss.io.atomic import atomic_path
from pcss.io.canonical import arrow_array, metadata, schema_with_metadata, validate


def read_parquet(path: str | Path, columns: list[str] | None = None) -> pa.Table:
    """Read a canonical tile, checked: missing column, wrong dtype, length mismatch, metadata
    that is not pcss's (``pcss.io.canonical.metadata``) → error. With ``columns``, only the
    metadata is checked."""
    try:
        table = pq.read_table(path, columns=columns)
    except (pa.ArrowInvalid, OSError) as exc:
        raise CloudFormatError(path, f"not a readable Parquet file ({exc})") from exc
    if columns is not None:
        metadata(table, path)
        return table
    return validate(table, path)


def write_parquet(table: pa.Table, path: str | Path) -> None:
    """Write a canonical tile atomically (validated first, so no bad tile is ever written)."""
    validate(table, path)
    with atomic_path(path) as tmp, write_errors(path, "Parquet"):
        pq.write_table(table, tmp, compression="zstd")


def write_feature_parquet(table: pa.Table, path: str | Path) -> None:
    """Write a feature (or other per-point) table atomically: numeric columns, no coordinates needed.

    Float features have few repeated values, so no dictionary encoding (Arrow would build one
    per column and then fall back to plain: most of the old write time); floats are stored
    byte-stream-split (the bytes of each value in four streams: exponents compress, mantissas
    do not) and compressed with LZ4. On 990,000 points x 50 columns (45 float32 features, 5
    int32 counts) this wrote in 0.65 s / 125 MB against 2.4 s / 146 MB for zstd with
    dictionaries (zstd level 1 on the same encoding: 1.06 s / 118 MB; no compression: 0.57 s /
    198 MB) - see benchmarks/features_speed.py, end-to-end case. No column statistics (min /
    max per row group, for skipping row groups by value: nothing filters per-point features
    by value): 0.42 -> 0.29 s on that table.
    """
    _check_numeric(table.schema, path)
    with atomic_path(path) as tmp, write_errors(path, "Parquet"):
        pq.write_table(table, tmp, **_feature_options(table.schema))


def write_feature_batches(batches: Iterable[Mapping[str, np.ndarray]], path: str | Path,
                          metadata: Mapping[str, Any], rows: int) -> None:
    """``write_feature_parquet`` of a table that comes in batches of rows: dicts of numpy
    columns (the same each time), one row group each; ``metadata``: its pcss metadata,
    ``rows``: its row count. Each batch is written before the next is asked for, so a producer
    may reuse its memory (``pcss.features.compute.feature_batches``); the first is taken
    before the file is opened, so that its errors leave nothing behind.
    """
    batches = iter(batches)
    first = next(batches, None)
    if first is None:
        raise ValueError("write_feature_batches: no batch")
    schema = schema_with_metadata(_batch_table(first).schema, metadata, rows)
    _check_numeric(schema, path)
    with atomic_path(path) as tmp, write_errors(path, "Parquet"):
        with pq.ParquetWriter(tmp, schema, **_feature_options(schema)) as writer:
            written = 0
            for batch in itertools.chain([first], batches):
                table = _batch_table(batch, schema)
                writer.write_table(table)
                written += table.num_rows
        if written != rows:
            raise ValueError(f"write_feature_batches: {written} rows in the batches, {rows} announced")


def _batch_table(batch: Mapping[str, np.ndarray], schema: pa.Schema | None = None) -> pa.Table:
    arrays = [arrow_array(v) for v in batch.values()]
    if schema is None:
        return pa.Table.from_arrays(arrays, names=list(batch))
    return pa.Table.from_arrays(arrays, schema=schema)


def _check_numeric(schema: pa.Schema, path: str | Path) -> None:
    for field in schema:
        if not (pa.types.is_integer(field.type) or pa.types.is_floating(field.type)):
            raise CloudFormatError(path, f"column {field.name!r} has non-numeric dtype {field.type}")


def _feature_options(schema: pa.Schema) -> dict[str, Any]:
    """The Parquet options of feature tables (see ``write_feature_parquet``)."""
    floats = [f.name for f in schema if pa.types.is_floating(f.type)]
    return dict(compression="lz4", use_dictionary=False, use_byte_stream_split=floats or False,
                write_statistics=False)
