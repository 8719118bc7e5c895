"""The predictions file: one predicted class per core point of a split's tiles, in tile order.

One Parquet column ``predicted`` (int16 class id, -1 where the point was not evaluated) and the
run's keys and class names as metadata (key ``pcss``). ``core_points`` gives the coordinates and
true classes those rows line up with, for figures.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pcss.errors import CloudFormatError
from pcss.io import canonical
from pcss.io.atomic import atomic_path, json_safe
from pcss.io.own_metadata import MAX_CLASSES, METADATA_WHERE, fields, optional, parse_object, strings
from pcss.io.tiles import core_mask

FORMAT = "pcss-core-predictions"
_CLASS_NAMES = fields({"class_names": optional(strings(MAX_CLASSES))})


def write_predictions(path, predicted: np.ndarray, metadata: Mapping[str, Any]) -> Path:
    """Write the predictions file (see module docstring) atomically."""
    table = pa.table({"predicted": pa.array(np.asarray(predicted, np.int16))})
    meta = {"format": FORMAT, **json_safe(dict(metadata))}
    table = table.replace_schema_metadata({"pcss": json.dumps(meta)})
    path = Path(path)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return path


def read_predictions(path) -> tuple[np.ndarray, dict[str, Any]]:
    """(predicted class per core point, metadata); CloudFormatError if not a predictions file."""
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise CloudFormatError(path, f"not a readable predictions file ({exc})") from exc
    meta = parse_object((table.schema.metadata or {}).get(b"pcss", b"{}"), path, METADATA_WHERE)
    if meta.get("format") != FORMAT or "predicted" not in table.column_names:
        raise CloudFormatError(path, "not a pcss predictions file")
    problem = _CLASS_NAMES(meta)
    if problem:
        raise CloudFormatError(path, f"{METADATA_WHERE}: {problem}")
    return table.column("predicted").to_numpy(), meta


def core_points(tiles: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """x, y (float64, the tiles' offset added back) and class of every core point, tile order:
    the points that a predictions file lines up with."""
    xys, classes = [], []
    for path in tiles:
        names = set(pq.read_schema(path).names)
        tab = pq.read_table(path, columns=[c for c in ("x", "y", "class", "core") if c in names])
        core = core_mask(tab)
        offset = canonical.metadata(tab, path).get("offset") or [0.0, 0.0, 0.0]
        xys.append(np.column_stack([tab.column("x").to_numpy()[core] + float(offset[0]),
                                    tab.column("y").to_numpy()[core] + float(offset[1])]))
        classes.append(tab.column("class").to_numpy()[core].astype(np.int64))
    return np.concatenate(xys), np.concatenate(classes)
