"""ReliefF (Kononenko 1994; thesis eq. 4.3): feature weights from nearest hits and misses.

For each of m sampled points R, with every feature scaled to [0, 1] over the scored points:

    W[f] += ( -mean_{H in k nearest hits} diff_f(R, H)
              + sum_{c != class(R)} P(c) / (1 - P(class(R))) * mean_{M in k nearest of c} diff_f(R, M) ) / m

with diff_f(a, b) = |a_f - b_f| and neighbours found by Manhattan distance (the sum of the
diffs, as Kononenko and WEKA's ReliefFAttributeEval). P is the class frequency over all scored
points. Means are over the neighbours that exist, so a class with fewer than k points still
counts fully.

Made fast for millions of points by one kd-tree per class (scipy cKDTree, parallel queries)
instead of distances to every point, and by the sample size m (``samples``). ``pool`` can
further restrict the neighbour search to a random subset of points; by default every scored
point is a candidate neighbour. Sampling is seeded, so scores are reproducible.
"""

from __future__ import annotations

import logging
from typing import Any, Sequence

import numpy as np
from scipy.spatial import cKDTree

from pcss.selection.data import FeatureInput, Prepared, Scores, make_scores, prepare

log = logging.getLogger(__name__)


def scale_unit(X: np.ndarray) -> np.ndarray:
    """Each column mapped to [0, 1]; a constant column becomes 0 (it can never differ)."""
    lo, hi = X.min(axis=0), X.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    return (X - lo) / span


def _neighbour_diffs(X: np.ndarray, members: np.ndarray, tree: cKDTree, targets: np.ndarray,
                     k: int, same_class: bool, workers: int) -> np.ndarray:
    """Sum over targets of the mean |diff| to their k nearest members (self excluded): shape (f,)."""
    want = min(k + int(same_class), len(members))
    if want == 0 or (same_class and want < 2):
        return np.zeros(X.shape[1])
    _, local = tree.query(X[targets], k=want, p=1, workers=workers)
    local = local.reshape(len(targets), want)
    if same_class:
        local = _drop_self(local, np.searchsorted(members, targets))
    diffs = np.abs(X[members[local]] - X[targets][:, None, :])
    return diffs.mean(axis=1).sum(axis=0)


def _drop_self(local: np.ndarray, self_local: np.ndarray) -> np.ndarray:
    """Remove each target from its own hit list; with exact duplicates it may not be listed,
    and then the farthest neighbour goes instead (keeping k hits)."""
    keep = local != self_local[:, None]
    missing = keep.all(axis=1)
    keep[missing, -1] = False
    return local[keep].reshape(len(local), local.shape[1] - 1)


def relieff_weights(data: Prepared, neighbours: int = 10, samples: int | None = 2000,
                    pool: int | None = None, seed: int = 0, workers: int = 1) -> np.ndarray:
    """ReliefF weight of each column of `data` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    X = scale_unit(data.X)
    n = len(data.y)
    candidates = np.sort(rng.choice(n, pool, replace=False)) if pool and pool < n else np.arange(n)
    m = len(candidates) if not samples or samples >= len(candidates) else samples
    targets = np.sort(rng.choice(candidates, m, replace=False))
    priors = data.priors()
    members = [candidates[data.y[candidates] == c] for c in range(data.n_classes)]
    trees = [cKDTree(X[idx]) if len(idx) else None for idx in members]
    weights = np.zeros(X.shape[1])
    for t_class in range(data.n_classes):
        t_points = targets[data.y[targets] == t_class]
        if not len(t_points):
            continue
        for c in range(data.n_classes):
            if trees[c] is None:
                continue
            total = _neighbour_diffs(X, members[c], trees[c], t_points, neighbours, c == t_class, workers)
            factor = -1.0 if c == t_class else priors[c] / (1.0 - priors[t_class])
            weights += factor * total
    log.info("ReliefF: %d sampled points, %d neighbours, %d candidate neighbours", m, neighbours, len(candidates))
    return weights / m


def relieff(features: FeatureInput, classes: Any, *, columns: Sequence[str] | None = None,
            ignore_class: int | None = None, neighbours: int = 10, samples: int | None = 2000,
            pool: int | None = None, seed: int = 0, workers: int = 1, source: Any = None) -> Scores:
    """ReliefF weight of every feature column; see the module docstring.

    `samples` is m (None = every point), `neighbours` is k, `workers` the kd-tree query threads.
    """
    data = prepare(features, classes, columns, ignore_class, source)
    weights = relieff_weights(data, neighbours, samples, pool, seed, workers)
    return make_scores("relieff", data, weights, neighbours=neighbours, samples=samples,
                       pool=pool, seed=seed)
