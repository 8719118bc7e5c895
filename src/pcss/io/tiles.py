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


def core_points(path: str | Path) -> int:
    """How many of a tile file's rows are its own (every row of a file without ``core``),
    read from that one column (CloudFormatError when the file is not a readable table)."""
    import pyarrow.parquet as pq   # here: the Snakefile imports this module for its manifests

    try:
        schema = pq.read_schema(path)
        if "core" not in schema.names:
            return pq.ParquetFile(path).metadata.num_rows
        return int(np.count_nonzero(core_mask(pq.read_table(path, columns=["core"]))))
    except (pa.ArrowInvalid, OSError) as exc:
        raise CloudFormatError(path, f"not a readable cloud tile ({exc})") from exc


def read_manifest(out_dir: str | Path) -> dict:
    """The manifest of a complete tiled folder (CloudFormatError when absent: incomplete)."""
    path = Path(out_dir) / MANIFEST
    if not path.is_file():
        raise CloudFormatError(path, "no tiling manifest: the folder is missing or was not finished")
    return json.loads(path.read_text())


def tile_paths(out_dir: str | Path) -> list[Path]:
    """The tile files of a complete tiled folder, in manifest order."""
    return [Path(out_dir) / t["file"] for t in read_manifest(out_dir)["tiles"]]


def tile_parts(out_dir: str | Path, min_points: int) -> list[list[str]]:
    """The tiles of a complete tiled folder in groups of at least ``min_points`` points (core
    and buffer), in manifest order: one feature job per group. A tile that size or larger is a
    group of its own; the last group takes what is left. Each group lists tile ids (file stems).

    Why: a feature job's start-up (an interpreter, pcss, pyarrow, the kernels) costs about 1.5 s,
    more than computing a tile of 50,000 points; grouping keeps large tiles parallel and makes
    small ones share one start-up. The groups depend on the tiling alone, so what a changed
    tiling or feature parameter reruns is the same as with one job per tile."""
    if min_points < 1:
        raise ValueError(f"min_points must be at least 1, got {min_points}")
    parts, current, points = [], [], 0
    for tile in read_manifest(out_dir)["tiles"]:
        size = tile.get("points") if isinstance(tile, dict) else None
        if not isinstance(tile.get("file") if isinstance(tile, dict) else None, str) \
                or not isinstance(size, int) or isinstance(size, bool) or size < 0:
            raise CloudFormatError(Path(out_dir) / MANIFEST, f"a tile entry without a file name and a "
                                   f"point count ({str(tile)[:120]}): convert the split again")
        current.append(Path(tile["file"]).stem)
        points += size
        if points >= min_points:
            parts.append(current)
            current, points = [], 0
    if current:
        parts.append(current)
    return parts
