"""Fixtures for the feature tests: the real Autzen sample and a plain numpy reference.

The reference is deliberately naive and independent of pcss.features: scipy's cKDTree for
the neighbours, ``np.linalg.eigh`` per point, the textbook formulas written out again.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial import cKDTree

FEET = 0.3048006096012192
EIGEN = ("sum_of_eigenvalues", "omnivariance", "eigenentropy", "anisotropy", "planarity",
         "linearity", "surface_variation", "sphericity", "verticality", "normal_change_rate",
         "eigenvalue_1", "eigenvalue_2", "eigenvalue_3")


@pytest.fixture(scope="session")
def autzen_xyz(shared_data):
    """The Autzen ALS sample in metres (110,000 points), read with laspy directly."""
    laspy = pytest.importorskip("laspy")
    path = shared_data / "als" / "autzen_class.las"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    las = laspy.read(path)
    return np.column_stack([las.x, las.y, las.z]) * FEET


def reference_point(c: np.ndarray, i: int, idx: np.ndarray, support: float) -> dict:
    """Every neighbourhood feature of point i with neighbours idx (numpy, per point)."""
    n = len(idx)
    out = {name: np.nan for name in EIGEN + ("roughness", "height_difference")}
    out["volume_density"] = n / (4.0 / 3.0 * math.pi * support ** 3)
    X = c[idx]
    if n >= 2:
        out["height_difference"] = X[:, 2].max() - X[:, 2].min()
    if n >= 3:
        C = np.cov(X.T, bias=True)
        w, v = np.linalg.eigh(C)
        l = np.clip(w[::-1], 0.0, None)
        s = l.sum()
        e = l / s
        with np.errstate(divide="ignore", invalid="ignore"):
            ent = -np.sum(np.where(e > 0, e * np.log(np.where(e > 0, e, 1.0)), 0.0))
        out.update(sum_of_eigenvalues=s, omnivariance=np.prod(e) ** (1 / 3), eigenentropy=ent,
                   anisotropy=(l[0] - l[2]) / l[0], planarity=(l[1] - l[2]) / l[0],
                   linearity=(l[0] - l[1]) / l[0], surface_variation=l[2] / s,
                   sphericity=l[2] / l[0], verticality=1 - abs(v[2, 0]),
                   normal_change_rate=l[2] / s, eigenvalue_1=l[0], eigenvalue_2=l[1],
                   eigenvalue_3=l[2], _gap=(l[1] - l[2]) / l[0])
    if n >= 4:
        others = idx[idx != i]
        Y = c[others]
        m = Y.mean(axis=0)
        _, v2 = np.linalg.eigh(np.cov(Y.T, bias=True))
        out["roughness"] = abs((c[i] - m) @ v2[:, 0])
    return out


def reference_radius(xyz: np.ndarray, radius: float, query: np.ndarray) -> dict:
    """Reference features of the query points in spheres of ``radius`` (point included)."""
    c = xyz - xyz.min(axis=0)
    tree = cKDTree(c)
    lists = tree.query_ball_point(c[query], radius)
    rows = [reference_point(c, i, np.asarray(nb), radius) for i, nb in zip(query, lists)]
    return _columns(rows, [len(nb) for nb in lists])


def reference_knn(xyz: np.ndarray, k: int, distance: float, query: np.ndarray) -> dict:
    """Reference features of the k nearest within ``distance`` (point included)."""
    c = xyz - xyz.min(axis=0)
    tree = cKDTree(c)
    dist, idx = tree.query(c[query], k=k)
    rows, counts = [], []
    for i, d, nb in zip(query, dist, idx):
        keep = nb[d <= distance]
        support = d[k - 1] if len(keep) == k else distance
        rows.append(reference_point(c, i, keep, support))
        counts.append(len(keep))
    return _columns(rows, counts)


def reference_min_count(xyz: np.ndarray, m: int, distance: float, query: np.ndarray) -> dict:
    """Reference features of the sphere of ``distance`` grown to the m-th nearest point."""
    c = xyz - xyz.min(axis=0)
    tree = cKDTree(c)
    dist, _ = tree.query(c[query], k=min(m, len(c)))
    rows, counts = [], []
    for i, d in zip(query, dist):
        support = max(distance, d[-1])
        nb = np.asarray(tree.query_ball_point(c[i], support * (1 + 1e-12)))
        rows.append(reference_point(c, i, nb, support))
        counts.append(len(nb))
    return _columns(rows, counts)


def _columns(rows: list[dict], counts: list[int]) -> dict:
    names = sorted({k for r in rows for k in r})
    out = {k: np.array([r.get(k, np.nan) for r in rows], dtype=np.float64) for k in names}
    out["neighbours"] = np.array(counts)
    return out


@pytest.fixture(scope="session")
def reference():
    return SimpleNamespace(radius=reference_radius, knn=reference_knn,
                           min_count=reference_min_count, point=reference_point, EIGEN=EIGEN)
