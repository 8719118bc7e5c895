"""Superpoint Graph's graph: superedges between adjacent superpoints and their 13 features, as
the reference computes them (loicland/superpoint_graph, ``partition/graphs.py``,
``compute_sp_graph``).

- **Adjacency.** Two superpoints are adjacent where some of their points are: the reference
  takes every edge of the 3D Delaunay triangulation (``scipy.spatial.Delaunay``, its
  ``simplices``) whose ends lie in different superpoints; the cheaper alternative is the
  k-nearest-neighbour graph (``adjacency="knn"``). Both directions of each superedge are kept.
- **Per superpoint** (on its unique coordinates): centroid, size (points), and from the
  eigenvalues λ1 ≥ λ2 ≥ λ3 of its covariance: length λ1, surface √(λ1λ2 + 1e-10), volume
  √(λ1λ2λ3 + 1e-10).
- **Per superedge** i → j, over the point pairs (p in i, q in j) that make it: the mean offset
  q − p (3) and its standard deviation (3), the log ratios (log(a_i + 1e-10) − log(a_j + 1e-10))
  of length, surface, volume and size (4), and the centroid offset c_j − c_i (3): 13 in all.
  They are standardised later, with statistics of the training split.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay, QhullError, cKDTree

from pcss.points.cutpursuit import undirected_edges

EDGE_FEATURES = ("delta_mean_x", "delta_mean_y", "delta_mean_z", "delta_std_x", "delta_std_y",
                 "delta_std_z", "log_length_ratio", "log_surface_ratio", "log_volume_ratio",
                 "log_size_ratio", "centroid_dx", "centroid_dy", "centroid_dz")
_EPS = 1e-10


@dataclass
class Superedges:
    """``source[e] -> target[e]`` (both directions present), ``features[e]`` (13, in
    ``EDGE_FEATURES`` order), and per superpoint its centroid, size, length, surface, volume."""
    source: np.ndarray
    target: np.ndarray
    features: np.ndarray
    centroid: np.ndarray
    size: np.ndarray
    length: np.ndarray
    surface: np.ndarray
    volume: np.ndarray


def point_pairs(xyz: np.ndarray, adjacency: str = "delaunay", k: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of adjacent points (each once, p < q): the edges of the Delaunay tetrahedra or of
    the ``k``-nearest-neighbour graph."""
    n = len(xyz)
    if n < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if adjacency == "delaunay":
        if n < 5:
            a, b = np.triu_indices(n, 1)
        else:
            try:
                simplices = Delaunay(xyz).simplices.astype(np.int64)
            except QhullError:      # flat or otherwise degenerate points: joggled, as Qhull advises
                simplices = Delaunay(xyz, qhull_options="QJ").simplices.astype(np.int64)
            corners = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
            a = np.concatenate([simplices[:, i] for i, _ in corners])
            b = np.concatenate([simplices[:, j] for _, j in corners])
    elif adjacency == "knn":
        kk = min(k + 1, n)
        _, idx = cKDTree(xyz).query(xyz, k=kk)
        a, b = np.repeat(np.arange(n), kk - 1), idx[:, 1:].ravel()
    else:
        raise ValueError(f"adjacency must be 'delaunay' or 'knn', not {adjacency!r}")
    p, q, _ = undirected_edges(a, b, np.ones(len(a)), n)
    return p, q


def superpoint_shapes(xyz: np.ndarray, superpoint: np.ndarray, n_superpoints: int):
    """Per superpoint on its unique coordinates: centroid, size, length, surface, volume."""
    unique = np.unique(np.column_stack([superpoint, xyz]), axis=0)
    sp, pts = unique[:, 0].astype(np.int64), unique[:, 1:]
    counts = np.bincount(sp, minlength=n_superpoints).astype(np.float64)
    centroid = np.stack([np.bincount(sp, weights=pts[:, j], minlength=n_superpoints) for j in range(3)], axis=1)
    centroid /= np.maximum(counts, 1)[:, None]
    d = pts - centroid[sp]
    cov = np.zeros((n_superpoints, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            cov[:, i, j] = cov[:, j, i] = np.bincount(sp, weights=d[:, i] * d[:, j], minlength=n_superpoints)
    cov /= np.maximum(counts, 1)[:, None, None]
    lam = np.clip(np.linalg.eigvalsh(cov)[:, ::-1], 0.0, None)
    size = np.bincount(superpoint, minlength=n_superpoints).astype(np.float64)
    return (centroid, size, lam[:, 0], np.sqrt(lam[:, 0] * lam[:, 1] + _EPS),
            np.sqrt(lam[:, 0] * lam[:, 1] * lam[:, 2] + _EPS))


def superedges(xyz: np.ndarray, superpoint: np.ndarray, adjacency: str = "delaunay", k: int = 10) -> Superedges:
    """The superedges of a labelled cloud (``superpoint[i] >= 0`` for every point) with their
    features (module docstring)."""
    xyz = np.asarray(xyz, np.float64)
    superpoint = np.asarray(superpoint, np.int64)
    if len(xyz) and superpoint.min() < 0:
        raise ValueError("every point needs a superpoint (drop the buffer's, -1, first)")
    n_sp = int(superpoint.max()) + 1 if len(superpoint) else 0
    centroid, size, length, surface, volume = superpoint_shapes(xyz, superpoint, n_sp)
    p, q = point_pairs(xyz, adjacency, k)
    across = superpoint[p] != superpoint[q]
    p, q = p[across], q[across]
    # both directions: (p in i, q in j) for i -> j, and the reverse pair for j -> i
    pp, qq = np.concatenate([p, q]), np.concatenate([q, p])
    i, j = superpoint[pp], superpoint[qq]
    key, edge_of = np.unique(i * max(n_sp, 1) + j, return_inverse=True)
    source, target = key // max(n_sp, 1), key % max(n_sp, 1)
    delta = xyz[qq] - xyz[pp]
    pairs = np.bincount(edge_of, minlength=key.size).astype(np.float64)[:, None]
    mean = np.stack([np.bincount(edge_of, weights=delta[:, c], minlength=key.size) for c in range(3)], axis=1) / pairs
    square = np.stack([np.bincount(edge_of, weights=delta[:, c] ** 2, minlength=key.size) for c in range(3)], axis=1)
    std = np.sqrt(np.clip(square / pairs - mean ** 2, 0.0, None))

    def log_ratio(a):
        return np.log(a[source] + _EPS) - np.log(a[target] + _EPS)

    features = np.column_stack([mean, std, log_ratio(length), log_ratio(surface), log_ratio(volume),
                                log_ratio(size), centroid[target] - centroid[source]])
    return Superedges(source, target, features, centroid, size, length, surface, volume)
