"""Random-forest feature importance per scale (thesis Figure 2.16), two ways.

- impurity: the forest's mean decrease in impurity (``feature_importances_``), what the thesis
  ranks. It is computed on the training data and is known to favour continuous, high-cardinality
  features;
- permutation: the drop in test accuracy when one column is shuffled
  (``sklearn.inspection.permutation_importance``), on a seeded test subsample for speed. It
  measures what the model uses on unseen points and is the check on the first.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np


def _forest(model):
    est = model[-1] if hasattr(model, "steps") else model
    if not hasattr(est, "feature_importances_"):
        raise ValueError(f"{type(est).__name__} has no impurity-based feature importances "
                         "(fit a random forest or a decision tree)")
    return est


def forest_importance(model, columns: Sequence[str], X_test=None, y_test=None, *,
                      n_repeats: int = 5, sample_size: int | None = 20_000, seed: int = 0,
                      threads: int | None = 1) -> dict[str, Any]:
    """Impurity importance of a fitted forest and, given test data, permutation importance
    (accuracy drop).

    Returns the body of an importance document (``pcss.results.importance``): ``{"columns",
    "impurity": {col: v}, "permutation": {col: {"mean", "std"}} | None, "n_repeats",
    "sample_size", "seed"}``, columns in the model's order, each ranking also given sorted in
    ``"ranked_*"``.
    """
    est = _forest(model)
    columns = list(columns)
    if len(columns) != len(est.feature_importances_):
        raise ValueError(f"{len(columns)} column names for {len(est.feature_importances_)} features")
    impurity = {c: float(v) for c, v in zip(columns, est.feature_importances_)}
    out = {"columns": columns, "impurity": impurity,
           "ranked_impurity": sorted(impurity, key=impurity.get, reverse=True),
           "permutation": None, "n_repeats": n_repeats, "sample_size": None, "seed": seed}
    if X_test is not None:
        perm, used = _permutation(model, X_test, y_test, n_repeats, sample_size, seed, threads)
        out["permutation"] = {c: {"mean": float(m), "std": float(s)}
                              for c, m, s in zip(columns, perm.importances_mean, perm.importances_std)}
        out["ranked_permutation"] = sorted(columns, key=lambda c: out["permutation"][c]["mean"],
                                           reverse=True)
        out["sample_size"] = used
    return out


def _permutation(model, X, y, n_repeats, sample_size, seed, threads):
    from sklearn.inspection import permutation_importance

    X = np.asarray(X, np.float32)
    y = np.asarray(y)
    if sample_size is not None and sample_size < len(y):
        idx = np.sort(np.random.default_rng(seed).choice(len(y), size=int(sample_size), replace=False))
        X, y = X[idx], y[idx]
    # n_jobs=1: the forest already predicts on `threads` cores; nesting would oversubscribe.
    result = permutation_importance(model, X, y, scoring="accuracy", n_repeats=n_repeats,
                                    random_state=seed, n_jobs=1)
    return result, int(len(y))
