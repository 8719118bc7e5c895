"""Superpoint Graph's graph of a split, from its tiles and their superpoint tables.

The partition runs tile by tile (``pcss.points.partition``: one job per group of tiles, each
superpoint inside its tile's core); this step joins a split's tiles, in manifest order, into
the one graph the network trains or predicts on:

- every core point gets a split-wide superpoint id (the tile's ids shifted past the previous
  tiles'), so that ``superpoint`` is row-aligned with ``pcss.points.data.read_split`` of any of
  the split's subsets (the same tiles, the same core points, the same order);
- per superpoint: its point count, centroid and class histogram (the tile's labels);
- the superedges and their 13 features (``pcss.points.superedges``) on the split's points
  voxelised at the partition's voxel (the cloud the reference partitions and links), so that
  superpoints of neighbouring tiles are linked too.

Each superpoint table is checked against its tile (completeness record, rows, fingerprint)
before it is used, as feature tables are.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Sequence

import numpy as np
import pyarrow.parquet as pq

from pcss.errors import CloudFormatError
from pcss.features.sets import FINGERPRINT_COLUMNS, check_record, record_of, tile_fingerprint
from pcss.io import canonical
from pcss.io.tiles import core_mask
from pcss.points.partition import RECORD_SPEC, SUPERPOINT, voxelise
from pcss.points.spg_data import class_histograms
from pcss.points.superedges import superedges

log = logging.getLogger(__name__)
ADJACENCIES = ("delaunay", "knn")


def read_tile_superpoints(tile_file: str | Path, superpoint_file: str | Path, label: str = "class"):
    """(core xyz float64, core labels, local superpoint ids, class names) of one tile, its
    superpoint table checked against it."""
    present = set(pq.read_schema(tile_file).names)
    tile = pq.read_table(tile_file, columns=[c for c in (*FINGERPRINT_COLUMNS, "core", label) if c in present])
    table = pq.read_table(superpoint_file)
    check_record(superpoint_file, record_of(canonical.metadata(table)), tile_file, tile_rows=tile.num_rows,
                 table_rows=table.num_rows, fingerprint=tile_fingerprint(tile), spec=RECORD_SPEC,
                 what="superpoint table")
    core = core_mask(tile)
    xyz = np.column_stack([tile.column(c).to_numpy() for c in ("x", "y", "z")]).astype(np.float64)[core]
    names = canonical.metadata(tile).get("class_names")
    if label not in tile.column_names or not names:
        raise CloudFormatError(tile_file, f"tile without its label column {label!r} or its class_names")
    labels = tile.column(label).to_numpy(zero_copy_only=False).astype(np.int64)[core]
    local = table.column(SUPERPOINT).to_numpy().astype(np.int64)[core]
    if local.size and local.min() < 0:
        raise CloudFormatError(superpoint_file, f"{int((local < 0).sum())} core points without a superpoint")
    return xyz, labels, local, list(names)


def split_graph(tile_files: Sequence[str | Path], superpoint_files: Sequence[str | Path], *,
                adjacency: str = "delaunay", voxel: float = 0.05, k: int = 10,
                label: str = "class") -> dict[str, np.ndarray]:
    """The graph arrays of a split (``pcss.points.spg_data.GRAPH_ARRAYS``); ``superpoint_files[i]``
    belongs to ``tile_files[i]``."""
    if adjacency not in ADJACENCIES:
        raise ValueError(f"adjacency must be one of {ADJACENCIES}, not {adjacency!r}")
    if len(tile_files) != len(superpoint_files) or not tile_files:
        raise ValueError(f"{len(tile_files)} tiles for {len(superpoint_files)} superpoint tables")
    xyz, labels, superpoint, counts, names = [], [], [], [], None
    shift = 0
    for tile_file, sp_file in zip(tile_files, superpoint_files):
        t_xyz, t_labels, local, t_names = read_tile_superpoints(tile_file, sp_file, label)
        if names is None:
            names = t_names
        elif t_names != names:
            raise CloudFormatError(tile_file, f"class names {t_names} differ from the split's first tile's {names}")
        # ids of a tile are 0.. with none missing (cut pursuit's components): compact them anyway
        ids, local = np.unique(local, return_inverse=True)
        xyz.append(t_xyz)
        labels.append(t_labels)
        superpoint.append(local.ravel() + shift)
        counts.append(len(t_xyz))
        shift += len(ids)
    if names is None:
        raise ValueError("no tiles")
    arrays = cloud_graph(np.concatenate(xyz), np.concatenate(labels), np.concatenate(superpoint), names,
                         adjacency=adjacency, voxel=voxel, k=k)
    return {**arrays, "tiles": np.array([Path(t).stem for t in tile_files]),
            "tile_points": np.array(counts, np.int64)}


def cloud_graph(xyz: np.ndarray, labels: np.ndarray, superpoint: np.ndarray, class_names: Sequence[str], *,
                adjacency: str = "delaunay", voxel: float = 0.05, k: int = 10) -> dict[str, np.ndarray]:
    """The graph arrays of one cloud whose every point has a superpoint 0..S-1 (all present);
    the tiles are the caller's (one cloud: a single tile of every point)."""
    xyz = np.asarray(xyz, np.float64)
    superpoint = np.asarray(superpoint, np.int64)
    n_sp = int(superpoint.max()) + 1 if superpoint.size else 0
    size = np.bincount(superpoint, minlength=n_sp)
    centroid = np.stack([np.bincount(superpoint, weights=xyz[:, j], minlength=n_sp) for j in range(3)], axis=1)
    centroid /= np.maximum(size, 1)[:, None]
    voxels = voxelise(xyz, voxel, group=superpoint)
    node_sp = np.zeros(len(voxels.xyz), np.int64)
    node_sp[voxels.of_point] = superpoint
    edges = superedges(voxels.xyz, node_sp, adjacency=adjacency, k=k)
    log.info("%d points, %d superpoints, %d superedges (%s on %d voxels)", len(xyz), n_sp,
             len(edges.source), adjacency, len(voxels.xyz))
    return {"superpoint": superpoint, "size": size.astype(np.int64), "centroid": centroid,
            "histogram": class_histograms(superpoint, np.asarray(labels, np.int64), n_sp, len(class_names)),
            "source": edges.source, "target": edges.target, "edge_features": edges.features,
            "tiles": np.array(["cloud"]), "tile_points": np.array([len(xyz)], np.int64),
            "class_names": np.array(list(class_names))}
