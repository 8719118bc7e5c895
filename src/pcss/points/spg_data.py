"""Superpoint Graph's data: the graph file of a split and the network's inputs drawn from it.

**The graph file** (one per split, ``.npz`` read with ``allow_pickle=False``, so that loading
executes nothing): per point of the split (its tiles' core points in manifest order) its
``superpoint``; per superpoint its ``size``, ``centroid`` and class histogram ``histogram``
(points per class, for the training target, its majority, and for point-wise metrics); the
superedges ``source`` / ``target`` and their 13 ``edge_features``. ``read_graph`` checks every
array's presence, dtype and shape against the others, and names the file and the array
otherwise.

**Inputs** (``sample_superpoints``), as the reference loads a superpoint: ``points`` points
drawn at random from it (with replacement; a superpoint of fewer points is padded by drawing
its points again), x, y, z centred on the drawn points' mean and divided by their diameter (the
largest side of their bounding box), the other channels as given; the diameter goes to the
network after the max-pool. A superpoint of fewer than ``min_points`` points is not drawn (the
network gives it a zero embedding). At test time each superpoint's draw is seeded by its id, so
that a test pass is repeatable.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from pcss.errors import CloudFormatError
from pcss.io.atomic import atomic_path

GRAPH_ARRAYS = {"superpoint": (np.integer, 1), "size": (np.integer, 1), "centroid": (np.floating, 2),
                "histogram": (np.integer, 2), "source": (np.integer, 1), "target": (np.integer, 1),
                "edge_features": (np.floating, 2), "tiles": (np.str_, 1), "tile_points": (np.integer, 1),
                "class_names": (np.str_, 1)}


def class_histograms(superpoint: np.ndarray, labels: np.ndarray, n_superpoints: int, n_classes: int,
                     ignore: int = -1) -> np.ndarray:
    """(S, classes) points per class of each superpoint; labels equal to ``ignore`` not counted."""
    keep = labels != ignore
    flat = superpoint[keep] * n_classes + labels[keep]
    return np.bincount(flat, minlength=n_superpoints * n_classes).reshape(n_superpoints, n_classes)


def write_graph(path: str | Path, arrays: Mapping[str, np.ndarray]) -> Path:
    """The graph file, atomically (``check_graph`` first: a bad graph is never written)."""
    check_graph(dict(arrays), path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **{k: np.asarray(arrays[k]) for k in GRAPH_ARRAYS})
    return Path(path)


def read_graph(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a graph file, checked (CloudFormatError naming the file and the array)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise CloudFormatError(path, f"not a readable superpoint graph ({exc})") from exc
    check_graph(arrays, path)
    return arrays


def check_graph(arrays: dict[str, np.ndarray], path: str | Path | None = None) -> None:
    for name, (kind, ndim) in GRAPH_ARRAYS.items():
        if name not in arrays:
            raise CloudFormatError(path, f"superpoint graph without its array {name!r}")
        a = np.asarray(arrays[name])
        if not np.issubdtype(a.dtype, kind) or a.ndim != ndim:
            raise CloudFormatError(path, f"superpoint graph array {name!r} is {a.dtype} of {a.ndim} dimension(s), "
                                         f"not {kind.__name__} of {ndim}")
    n_sp = len(arrays["size"])
    problems = []
    if arrays["centroid"].shape != (n_sp, 3):
        problems.append(f"'centroid' has shape {arrays['centroid'].shape}, not ({n_sp}, 3)")
    if len(arrays["histogram"]) != n_sp:
        problems.append(f"'histogram' has {len(arrays['histogram'])} rows for {n_sp} superpoints")
    if arrays["histogram"].shape[1] != len(arrays["class_names"]):
        problems.append(f"'histogram' has {arrays['histogram'].shape[1]} columns for "
                        f"{len(arrays['class_names'])} class names")
    if len(arrays["tiles"]) != len(arrays["tile_points"]) or \
            int(np.sum(arrays["tile_points"])) != len(arrays["superpoint"]):
        problems.append("'tiles' and 'tile_points' do not count the points of 'superpoint'")
    sp = arrays["superpoint"]
    if sp.size and (sp.min() < 0 or sp.max() >= n_sp):
        problems.append(f"'superpoint' holds ids outside 0..{n_sp - 1}")
    elif sp.size and not np.array_equal(np.bincount(sp, minlength=n_sp), arrays["size"]):
        problems.append("'size' does not count the points of each superpoint")
    e = len(arrays["source"])
    if len(arrays["target"]) != e or arrays["edge_features"].shape[0] != e:
        problems.append("'source', 'target' and 'edge_features' disagree on the number of superedges")
    for end in ("source", "target"):
        if e and (arrays[end].min() < 0 or arrays[end].max() >= n_sp):
            problems.append(f"{end!r} holds ids outside 0..{n_sp - 1}")
    if problems:
        raise CloudFormatError(path, "superpoint graph: " + "; ".join(problems))


def edge_statistics(edge_features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and deviation of each edge feature (of the training split), for ``standardise``."""
    mean = edge_features.mean(axis=0) if len(edge_features) else np.zeros(edge_features.shape[1])
    std = edge_features.std(axis=0) if len(edge_features) else np.ones(edge_features.shape[1])
    return mean, np.where(std > 0, std, 1.0)


def standardise(edge_features: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    return (edge_features - mean) / std


@dataclass(frozen=True)
class Members:
    """The points of every superpoint: ``order[starts[k]:starts[k + 1]]`` are superpoint k's
    (computed once per cloud: a draw then costs its superpoints, not a sort of the cloud)."""
    order: np.ndarray
    starts: np.ndarray

    @classmethod
    def of(cls, superpoint: np.ndarray, n_superpoints: int | None = None) -> "Members":
        superpoint = np.asarray(superpoint, np.int64)
        n = int(superpoint.max()) + 1 if n_superpoints is None and superpoint.size else int(n_superpoints or 0)
        order = np.argsort(superpoint, kind="stable")
        return cls(order, np.searchsorted(superpoint[order], np.arange(n + 1)))

    def __call__(self, k: int) -> np.ndarray:
        return self.order[self.starts[k]:self.starts[k + 1]]


def sample_superpoints(xyz: np.ndarray, channels: np.ndarray | None, members: Members, ids: np.ndarray,
                       points: int = 128, min_points: int = 40, rng: np.random.Generator | None = None,
                       seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(inputs (len(ids), 3 + channels, points), diameters, counts) of the superpoints ``ids``
    (module docstring). ``rng`` draws at training time; without it each superpoint's draw is
    seeded by ``seed`` and its id (test time). Superpoints under ``min_points`` get zeros."""
    c = channels.shape[1] if channels is not None and channels.ndim == 2 else 0
    out = np.zeros((len(ids), 3 + c, points), np.float32)
    diameters = np.zeros(len(ids), np.float32)
    counts = np.zeros(len(ids), np.int64)
    for row, k in enumerate(np.asarray(ids, np.int64)):
        mine = members(int(k))
        counts[row] = len(mine)
        if len(mine) < min_points:
            continue
        draw = rng if rng is not None else np.random.default_rng([seed, int(k)])
        if len(mine) >= points:
            pick = mine[draw.choice(len(mine), points)]
        else:
            pick = np.concatenate([mine, mine[draw.choice(len(mine), points - len(mine))]])
        p = xyz[pick].astype(np.float64)
        diameter = float((p.max(axis=0) - p.min(axis=0)).max())
        out[row, :3] = ((p - p.mean(axis=0)) / (diameter + 1e-10)).T
        if c:
            out[row, 3:] = channels[pick].T
        diameters[row] = diameter
    return out, diameters, counts


def augment(inputs: np.ndarray, counts: np.ndarray, rng: np.random.Generator, *, rotate: bool = True,
            jitter: float = 0.01, clip: float = 0.05, min_points: int = 40) -> np.ndarray:
    """The reference's training augmentation of each drawn superpoint (``learning/spg.py``,
    ``augment_cloud``): its x, y turned about z by an angle of its own, then every channel
    jittered by N(0, ``jitter``) clipped at ``clip``. Rows under ``min_points`` stay zero."""
    drawn = np.flatnonzero(counts >= min_points)
    if rotate and len(drawn):
        angle = rng.uniform(0.0, 2 * np.pi, size=len(drawn))
        cos, sin = np.cos(angle)[:, None], np.sin(angle)[:, None]
        x, y = inputs[drawn, 0].copy(), inputs[drawn, 1].copy()
        inputs[drawn, 0], inputs[drawn, 1] = cos * x - sin * y, sin * x + cos * y
    if jitter > 0 and len(drawn):
        noise = np.clip(jitter * rng.standard_normal(inputs[drawn].shape), -clip, clip)
        inputs[drawn] += noise.astype(np.float32)
    return inputs


def subsample_graph(sizes: np.ndarray, source: np.ndarray, target: np.ndarray, rng: np.random.Generator,
                    neighbourhoods: int = 100, order: int = 3, max_big: int = 512,
                    min_points: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """A training sample of a superpoint graph, as the reference draws one: the superpoints in
    a random order; the union of ``neighbourhoods`` random neighbourhoods of ``order`` hops;
    then the first of those (in the random order) up to ``max_big`` superpoints of at least
    ``min_points`` points (so a neighbourhood may be cut: an augmentation). Returns the kept
    superpoints (ids, in the random order) and the superedges among them (indices into
    ``source`` / ``target``). A value of 0 switches a step off."""
    n = len(sizes)
    rank = rng.permutation(n) if 0 < max_big < n else np.arange(n)      # new position of each id
    if 0 < neighbourhoods < n:
        from scipy.sparse import coo_matrix

        adjacency = coo_matrix((np.ones(len(source), bool), (source, target)), shape=(n, n)).tocsr()
        adjacency = adjacency + adjacency.T
        reached = np.zeros(n, bool)
        reached[rng.choice(n, size=neighbourhoods, replace=False)] = True
        for _ in range(order):
            reached |= adjacency.dot(reached.astype(np.int8)) > 0
        subset = np.flatnonzero(reached)
    else:
        subset = np.arange(n)
    subset = subset[np.argsort(rank[subset], kind="stable")]
    if 0 < max_big < len(subset):
        big = np.cumsum(sizes[subset] >= min_points)
        subset = subset[:int(np.searchsorted(big, max_big, side="right"))]
    keep = np.zeros(n, bool)
    keep[subset] = True
    return subset, np.flatnonzero(keep[source] & keep[target])
