"""SemanticKITTI-style scans: ``.bin`` (float32 x, y, z, remission) and ``.label`` (uint32).

The label's low 16 bits are the semantic id (``label``), the high 16 bits the instance id
(``instance``). Class maps are not applied here: the converter does that from config.

Scans stored as a fixed grid (RELLIS-3D Ouster: 64 x 2048 = 131,072 points including zero
returns) get ``ring`` and ``column`` columns with ``grid=``. Measured on RELLIS-3D
``utils/example/000104.bin``: the order is column-major with the ring cycling fastest (point i
is ring i % 64, column i // 64). Grouping by i % 64 gives rings whose elevation asin(z/r) is
constant to 4e-7 degrees (ring 0 at +17.0 degrees down to ring 63 at -16.4), whereas the rows
of a (64, 2048) reshape spread over 6 degrees each: the sample README's "row-major by ring" is
wrong, DATASETS.md is right.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pyarrow as pa

from pcss.errors import CloudFormatError
from pcss.io.atomic import atomic_path
from pcss.io.canonical import make_table
from pcss.io.inputs import input_file

_POINT_BYTES = 16  # 4 x float32
# scan folder -> label folder, for the SemanticKITTI and RELLIS-3D layouts.
LABEL_FOLDERS = {
    "velodyne": "labels",
    "os1_cloud_node_kitti_bin": "os1_cloud_node_semantickitti_label_id",
    "vel_cloud_node_kitti_bin": "vel_cloud_node_semantickitti_label_id",
}
GRID_ORDERS = ("column_major", "row_major")


def read_kitti(path: str | Path, label_path: str | Path | None = None, require_labels: bool = False,
               grid: Mapping[str, Any] | None = None, read_labels: bool = True) -> pa.Table:
    """Read a scan (and its labels, when found or given) into a canonical table.

    `grid` = {"rings": R, "columns": C, "order": "column_major" | "row_major"} adds ring and
    column ids; column_major (ring fastest) is the measured RELLIS-3D Ouster order and the default.
    `read_labels=False` reads the points alone, whatever label file lies beside them (a caller
    that needs no labels is not stopped by a missing or damaged one).
    """
    path = Path(path)
    points = _points(path)
    columns = {"x": points[:, 0].astype(np.float64), "y": points[:, 1].astype(np.float64),
               "z": points[:, 2].astype(np.float64), "intensity": points[:, 3]}
    meta: dict[str, Any] = {"source": str(path), "unit": "m"}
    if not read_labels:
        labels = None
    else:
        labels = Path(label_path) if label_path is not None else find_labels(path)
    if labels is not None:
        raw = _labels(labels, len(points), path)
        columns["label"] = (raw & 0xFFFF).astype(np.int32)
        columns["instance"] = (raw >> 16).astype(np.int32)
        meta["labels"] = str(labels)
    elif require_labels:
        raise CloudFormatError(path, "no label file found (looked beside the scan and in the labels folder)")
    if grid is not None:
        columns.update(_grid(path, len(points), grid))
    return make_table(columns, meta, source=path)


def find_labels(path: Path) -> Path | None:
    """The label file of a scan: beside it, or in the label folder next to its scan folder."""
    candidates = [path.with_suffix(".label")]
    folder = LABEL_FOLDERS.get(path.parent.name)
    if folder is not None:
        candidates.append(path.parent.parent / folder / (path.stem + ".label"))
    # anything under the name (a folder, a named pipe, a broken link) is found, then refused by
    # _labels naming it: read as "no labels" it would give a scan without its truth silently
    return next((c for c in candidates if os.path.lexists(c)), None)


def _points(path: Path) -> np.ndarray:
    size = input_file(path).stat().st_size   # a folder or a named pipe under a scan's name: named
    if size == 0:
        raise CloudFormatError(path, "empty file (no points)")
    if size % _POINT_BYTES:
        raise CloudFormatError(
            path, f"truncated or not a KITTI scan: {size} bytes is not a multiple of 16 "
                  f"(float32 x, y, z, remission per point)")
    return np.fromfile(path, dtype="<f4").reshape(-1, 4).astype(np.float32)


def _labels(labels: Path, count: int, scan: Path) -> np.ndarray:
    if not os.path.lexists(labels):
        raise CloudFormatError(labels, f"label file for {scan} does not exist")
    input_file(labels)
    size = labels.stat().st_size
    if size % 4:
        raise CloudFormatError(labels, f"truncated label file: {size} bytes is not a multiple of 4 (uint32)")
    if size // 4 != count:
        raise CloudFormatError(labels, f"label count {size // 4} differs from the point count {count} of {scan}")
    return np.fromfile(labels, dtype="<u4")


def _grid(path: Path, count: int, grid: Mapping[str, Any]) -> dict[str, np.ndarray]:
    try:
        rings, width = int(grid["rings"]), int(grid["columns"])
    except (KeyError, TypeError, ValueError) as exc:
        raise CloudFormatError(path, f"grid needs integer 'rings' and 'columns', got {dict(grid)}") from exc
    order = grid.get("order", "column_major")
    if order not in GRID_ORDERS:
        raise CloudFormatError(path, f"grid order {order!r} unknown; use one of {GRID_ORDERS}")
    if rings * width != count:
        raise CloudFormatError(path, f"{count} points do not fill a {rings} x {width} grid")
    index = np.arange(count, dtype=np.int64)
    if order == "column_major":  # ring cycles fastest
        ring, column = index % rings, index // rings
    else:
        ring, column = index // width, index % width
    return {"ring": ring.astype(np.int32), "column": column.astype(np.int32)}


def label_path_for(path: Path) -> Path:
    """Where write_kitti puts the labels of `path`: the sibling label folder, else beside it."""
    folder = LABEL_FOLDERS.get(path.parent.name)
    if folder is not None:
        return path.parent.parent / folder / (path.stem + ".label")
    return path.with_suffix(".label")


def write_kitti(table: pa.Table, path: str | Path) -> None:
    """Write the scan as float32 .bin and, with a label column, the uint32 .label; both atomic.

    Coordinates are stored as float32 (the format's precision); a missing intensity is written
    as 0 and a missing instance as 0.
    """
    path = Path(path)
    n = table.num_rows
    scan = np.empty((n, 4), dtype="<f4")
    for i, name in enumerate(("x", "y", "z", "intensity")):
        scan[:, i] = table.column(name).to_numpy() if name in table.column_names else 0
    raw = _encode_labels(table, path) if "label" in table.column_names else None
    with atomic_path(path) as tmp_bin:
        scan.tofile(tmp_bin)
        if raw is not None:
            with atomic_path(label_path_for(path)) as tmp_label:
                raw.tofile(tmp_label)


def _encode_labels(table: pa.Table, path: Path) -> np.ndarray:
    label = table.column("label").to_numpy().astype(np.int64)
    instance = (table.column("instance").to_numpy().astype(np.int64)
                if "instance" in table.column_names else np.zeros_like(label))
    for name, values in (("label", label), ("instance", instance)):
        if values.size and (values.min() < 0 or values.max() > 0xFFFF):
            raise CloudFormatError(path, f"column {name!r} does not fit 16 bits (0..65535): "
                                         f"{values.min()}..{values.max()}")
    return (label | (instance << 16)).astype("<u4")
