"""The tile format's shared parts: which rows are a tile's own, and a tiled folder's manifest.

A tile (``pcss.datasets.tiling`` writes them) is a canonical cloud table plus ``point_index``
(the row's index in the source) and ``core`` (1 for the tile's own points, 0 for the buffer that
only serves as neighbours). A tiled folder is complete when its ``manifest.json`` exists.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa

from pcss.errors import CloudFormatError

MANIFEST = "manifest.json"
RESERVED = ("point_index", "core")


def core_mask(table: pa.Table) -> np.ndarray:
    """Boolean mask of a table's own points: its ``core`` column, or every row of a table
    without one (a whole cloud, not a tile)."""
    if "core" in table.column_names:
        return table.column("core").to_numpy(zero_copy_only=False).astype(bool)
    return np.ones(table.num_rows, dtype=bool)


def read_manifest(out_dir: str | Path) -> dict:
    """The manifest of a complete tiled folder (CloudFormatError when absent: incomplete)."""
    path = Path(out_dir) / MANIFEST
    if not path.is_file():
        raise CloudFormatError(path, "no tiling manifest: the folder is missing or was not finished")
    return json.loads(path.read_text())


def tile_paths(out_dir: str | Path) -> list[Path]:
    """The tile files of a complete tiled folder, in manifest order."""
    return [Path(out_dir) / t["file"] for t in read_manifest(out_dir)["tiles"]]
