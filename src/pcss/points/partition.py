"""Superpoint Graph's partition of a cloud into superpoints (geometrically simple parts), as its
reference does it (loicland/superpoint_graph, ``partition/partition.py``), with pcss's own cut
pursuit (``pcss.points.cutpursuit``):

1. a voxel grid (``voxel`` m): one node per occupied voxel, at the mean of its points;
2. per node, the covariance of the node and its ``k_geometric`` nearest nodes (divided by
   k + 1; eigenvalues λ1 ≥ λ2 ≥ λ3 clipped at 0), giving linearity (√λ1 − √λ2)/√λ1, planarity
   (√λ2 − √λ3)/√λ1, scattering √λ3/√λ1 and verticality u_z/‖u‖ with u = Σ λi |vi|;
3. the ``k_adjacency``-nearest-node graph, edge weight 1 / (1 + d / mean d);
4. ℓ0 cut pursuit on the four features, verticality weighted ×2, at ``reg_strength``.

A tile (core points and a buffer, ``pcss.io.tiles``) is partitioned on its own: the buffer's
nodes serve as neighbours for the features only; the graph joins core nodes only, so every
superpoint lies inside the tile's core and tiles partition independently (one job each, holding
its tile only).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pyarrow as pa
from scipy.spatial import cKDTree

from pcss.features.sets import completeness_record, with_record
from pcss.features.tiles import write_part
from pcss.io import canonical
from pcss.io.tiles import core_mask
from pcss.points.cutpursuit import CutPursuitConfig, Partition, compile_split, cut_pursuit, undirected_edges

SUPERPOINT = "superpoint"
RECORD_SPEC = "partition"      # the completeness record's spec of a superpoint table

GEOMETRIC = ("linearity", "planarity", "scattering", "verticality")


@dataclass(frozen=True)
class PartitionConfig:
    """The reference's outdoor (Semantic3D) settings by default."""
    voxel: float = 0.05
    k_geometric: int = 45
    k_adjacency: int = 10
    verticality_weight: float = 2.0
    cut_pursuit: CutPursuitConfig = field(default_factory=lambda: CutPursuitConfig(reg_strength=0.8))

    def to_dict(self) -> dict:
        return {"voxel": self.voxel, "k_geometric": self.k_geometric, "k_adjacency": self.k_adjacency,
                "verticality_weight": self.verticality_weight,
                "cut_pursuit": dict(vars(self.cut_pursuit))}

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> "PartitionConfig":
        """The settings from a config mapping (keys as ``to_dict``; ``reg_strength`` may sit at
        the top level); unknown keys are a TypeError naming them."""
        doc = dict(doc)
        search = dict(doc.pop("cut_pursuit", None) or {})
        if "reg_strength" in doc:
            search["reg_strength"] = doc.pop("reg_strength")
        search.setdefault("reg_strength", CutPursuitConfig(reg_strength=0.8).reg_strength)
        return cls(**doc, cut_pursuit=CutPursuitConfig(**search))


@dataclass
class Voxels:
    """``xyz``: one node per occupied voxel (mean of its points); ``of_point[i]``: point i's node."""
    xyz: np.ndarray
    of_point: np.ndarray
    counts: np.ndarray


def voxelise(xyz: np.ndarray, size: float, group: np.ndarray | None = None) -> Voxels:
    """Points to voxel nodes of ``size`` m (``size`` 0: one node per point). Points of
    different ``group`` (a tile's core and buffer) never share a node. Nodes are numbered in
    Morton (z-curve) order, so that neighbours in space are near in memory (the minimum cuts
    and the neighbour searches walk the graph node by node)."""
    xyz = np.asarray(xyz, np.float64)
    if size <= 0 or len(xyz) == 0:
        nodes, of_point, counts = xyz.copy(), np.arange(len(xyz)), np.ones(len(xyz), np.int64)
    else:
        cells = np.floor((xyz - xyz.min(axis=0)) / size).astype(np.int64)
        if group is not None:
            cells = np.column_stack([cells, np.asarray(group, np.int64)])
        _, of_point, counts = np.unique(cells, axis=0, return_inverse=True, return_counts=True)
        of_point = of_point.ravel()
        sums = np.stack([np.bincount(of_point, weights=xyz[:, j], minlength=len(counts)) for j in range(3)], axis=1)
        nodes = sums / counts[:, None]
    order = morton_order(nodes)
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    return Voxels(nodes[order], rank[of_point], counts[order])


def morton_order(xyz: np.ndarray, bits: int = 21) -> np.ndarray:
    """The permutation that sorts points along a Morton curve (``bits`` per axis over the
    points' bounding box)."""
    if len(xyz) == 0:
        return np.zeros(0, np.int64)
    low, extent = xyz.min(axis=0), float((xyz.max(axis=0) - xyz.min(axis=0)).max())
    q = np.floor((xyz - low) / (extent if extent > 0 else 1.0) * (2 ** bits - 1)).astype(np.uint64)
    code = _spread(q[:, 0]) | (_spread(q[:, 1]) << np.uint64(1)) | (_spread(q[:, 2]) << np.uint64(2))
    return np.argsort(code, kind="stable")


def _spread(x: np.ndarray) -> np.ndarray:
    """The bits of ``x`` (21 of them) two apart: bit i to bit 3i."""
    x = x & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        x = (x | (x << np.uint64(shift))) & np.uint64(mask)
    return x


def geometric_features(xyz: np.ndarray, k: int, threads: int = 1, tree: cKDTree | None = None) -> np.ndarray:
    """(n, 4) linearity, planarity, scattering, verticality of each node from itself and its
    ``k`` nearest nodes (fewer where the cloud has fewer)."""
    n = len(xyz)
    if n == 0:
        return np.zeros((0, 4))
    tree = tree if tree is not None else cKDTree(xyz)
    kk = min(k + 1, n)
    out = np.empty((n, 4))
    for lo in range(0, n, 200_000):          # bounded memory: (chunk, k, 3) at a time
        q = xyz[lo:lo + 200_000]
        _, idx = tree.query(q, k=kk, workers=threads)
        idx = idx.reshape(len(q), kk)
        nb = xyz[idx] - xyz[idx].mean(axis=1, keepdims=True)
        cov = np.einsum("nki,nkj->nij", nb, nb) / kk
        values, vectors = np.linalg.eigh(cov)          # ascending
        values = np.clip(values[:, ::-1], 0.0, None)   # λ1 ≥ λ2 ≥ λ3
        vectors = vectors[:, :, ::-1]
        root = np.sqrt(values)
        safe = np.where(root[:, 0] > 0, root[:, 0], 1.0)
        u = (np.abs(vectors) * values[:, None, :]).sum(axis=2)
        norm = np.linalg.norm(u, axis=1)
        out[lo:lo + len(q), 0] = (root[:, 0] - root[:, 1]) / safe
        out[lo:lo + len(q), 1] = (root[:, 1] - root[:, 2]) / safe
        out[lo:lo + len(q), 2] = root[:, 2] / safe
        out[lo:lo + len(q), 3] = np.divide(u[:, 2], norm, out=np.zeros(len(q)), where=norm > 0)
        flat = root[:, 0] <= 0                          # all points equal: no shape
        out[lo:lo + len(q)][flat] = 0.0
    return out


def adjacency(xyz: np.ndarray, k: int, threads: int = 1, tree: cKDTree | None = None):
    """The directed ``k``-nearest-node graph (source, target, distance), self excluded."""
    n = len(xyz)
    kk = min(k + 1, n)
    if kk < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    tree = tree if tree is not None else cKDTree(xyz)
    dist, idx = tree.query(xyz, k=kk, workers=threads)
    source = np.repeat(np.arange(n), kk - 1)
    return source, idx[:, 1:].ravel().astype(np.int64), dist[:, 1:].ravel()


def edge_weights(distance: np.ndarray) -> np.ndarray:
    """1 / (1 + d / mean d), the reference's weights (λ_edge = 1)."""
    mean = float(distance.mean()) if distance.size else 1.0
    return 1.0 / (1.0 + distance / (mean if mean > 0 else 1.0))


@dataclass
class PartitionGraph:
    """What cut pursuit is given: node features and the undirected weighted graph."""
    features: np.ndarray
    u: np.ndarray
    v: np.ndarray
    w: np.ndarray


def partition_graph(xyz: np.ndarray, config: PartitionConfig, threads: int = 1,
                    in_graph: np.ndarray | None = None) -> PartitionGraph:
    """Features and graph of nodes ``xyz``; only the nodes ``in_graph`` (bool) are joined by
    edges (all by default), the others serve as neighbours for the features."""
    tree = cKDTree(xyz)
    geo = geometric_features(xyz, config.k_geometric, threads, tree)
    features = geo * np.array([1.0, 1.0, 1.0, config.verticality_weight])
    if in_graph is None:
        source, target, dist = adjacency(xyz, config.k_adjacency, threads, tree)
    else:
        ids = np.flatnonzero(in_graph)
        source, target, dist = adjacency(xyz[ids], config.k_adjacency, threads)
        source, target = ids[source], ids[target]
    u, v, w = undirected_edges(source, target, edge_weights(dist), len(xyz))
    return PartitionGraph(features, u, v, w)


@dataclass
class CloudPartition:
    """``superpoint[i]``: point i's superpoint (-1: not partitioned, a buffer point); the
    cut pursuit result on the nodes, and the nodes."""
    superpoint: np.ndarray
    partition: Partition
    voxels: Voxels
    graph: PartitionGraph


def partition_cloud(xyz: np.ndarray, config: PartitionConfig = PartitionConfig(), core: np.ndarray | None = None,
                    threads: int = 1, progress=None) -> CloudPartition:
    """Superpoints of a cloud or of a tile (``core``: bool per point, the tile's own points;
    buffer points get superpoint -1). ``progress`` as in ``cut_pursuit``."""
    xyz = np.asarray(xyz, np.float64)
    core = np.ones(len(xyz), bool) if core is None else np.asarray(core, bool)
    voxels = voxelise(xyz, config.voxel, group=None if core.all() else core)
    node_core = np.zeros(len(voxels.xyz), bool)
    node_core[voxels.of_point[core]] = True
    graph = partition_graph(voxels.xyz, config, threads, None if node_core.all() else node_core)
    keep = np.flatnonzero(node_core)
    # cut pursuit on the core nodes only (the buffer's nodes have no edges: singletons)
    local = np.full(len(voxels.xyz), -1, np.int64)
    local[keep] = np.arange(len(keep))
    part = cut_pursuit(graph.features[keep], local[graph.u], local[graph.v], graph.w,
                       config.cut_pursuit, progress)
    node_sp = np.full(len(voxels.xyz), -1, np.int64)
    node_sp[keep] = part.components
    superpoint = node_sp[voxels.of_point]
    superpoint[~core] = -1
    return CloudPartition(superpoint, part, voxels, graph)


def tile_superpoints(tile: pa.Table, config: PartitionConfig = PartitionConfig(), threads: int = 1,
                     tile_file: str | Path | None = None, progress=None) -> pa.Table:
    """The superpoint table of one tile: ``superpoint`` per row (row-aligned with the tile;
    -1 for buffer rows, ids 0.. local to the tile), with the partition's settings and result in
    its metadata and the completeness record of ``pcss.features.sets`` (checked by readers)."""
    xyz = np.column_stack([tile.column(c).to_numpy() for c in ("x", "y", "z")]).astype(np.float64)
    result = partition_cloud(xyz, config, core=core_mask(tile), threads=threads, progress=progress)
    part = result.partition
    table = pa.table({SUPERPOINT: pa.array(result.superpoint.astype(np.int32))})
    meta = {"partition": config.to_dict(), "superpoints": part.n_components, "nodes": len(result.voxels.xyz),
            "energy": part.energy, "iterations": part.iterations}
    record = completeness_record(tile, tile_file, RECORD_SPEC, [], [SUPERPOINT])
    return with_record(canonical.with_metadata(table, meta), record)


def write_superpoint_part(tile_files: Iterable[str | Path], out_dir: str | Path,
                          config: PartitionConfig = PartitionConfig(), threads: int = 1,
                          on_table=None) -> list[Path]:
    """The superpoint tables of a group of tiles (``pcss.io.tiles.tile_parts``): the feature
    jobs' ``write_part`` with ``tile_superpoints``."""
    return write_part(tile_files, out_dir,
                      lambda tile, tile_file: tile_superpoints(tile, config, threads, tile_file), on_table)


def compile_kernels() -> None:
    """Compile (or load from numba's cache) the cut pursuit's and the minimum cut's kernels on
    a tiny tile (two surfaces, a buffer): setup.sh calls it, so that the first partition job or
    test does not spend twenty seconds compiling."""
    rng = np.random.default_rng(0)
    xyz = rng.uniform(0.0, 2.0, size=(2000, 3))
    xyz[:1000, 2] = 0.0
    partition_cloud(xyz, PartitionConfig(cut_pursuit=CutPursuitConfig(reg_strength=0.1)), core=xyz[:, 0] < 1.5)
    compile_split()
