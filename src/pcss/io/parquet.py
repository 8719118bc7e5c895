"""Canonical tiles as Parquet files: the one reader/writer every stage uses."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from pcss.errors import CloudFormatError
from pcss.io.atomic import atomic_path
from pcss.io.canonical import validate


def read_parquet(path: str | Path, columns: list[str] | None = None) -> pa.Table:
    """Read a canonical tile, checked: missing column, wrong dtype, length mismatch → error."""
    try:
        table = pq.read_table(path, columns=columns)
    except (pa.ArrowInvalid, OSError) as exc:
        raise CloudFormatError(path, f"not a readable Parquet file ({exc})") from exc
    if columns is not None:
        return table
    return validate(table, path)


def write_parquet(table: pa.Table, path: str | Path) -> None:
    """Write a canonical tile atomically (validated first, so no bad tile is ever written)."""
    validate(table, path)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def write_feature_parquet(table: pa.Table, path: str | Path) -> None:
    """Write a feature (or other per-point) table atomically: numeric columns, no coordinates needed."""
    for field in table.schema:
        if not (pa.types.is_integer(field.type) or pa.types.is_floating(field.type)):
            raise CloudFormatError(path, f"column {field.name!r} has non-numeric dtype {field.type}")
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")
