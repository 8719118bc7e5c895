"""Random-forest feature importance, for comparison with the filters (thesis Chapter 2).

Mean decrease in impurity (scikit-learn's ``feature_importances_``, Gini), the measure
Chapter 2's importance rankings come from. The forest is fitted on a seeded random sample of
the scored points (``sample``): importances settle long before a forest on millions of points
would finish, and the sample size is in the config.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from pcss.selection.data import FeatureInput, Prepared, Scores, make_scores, prepare


def forest_importances(data: Prepared, trees: int = 100, sample: int | None = 100_000,
                       max_depth: int | None = None, min_samples_leaf: int = 1, seed: int = 0,
                       jobs: int = 1) -> np.ndarray:
    from sklearn.ensemble import RandomForestClassifier

    rng = np.random.default_rng(seed)
    n = len(data.y)
    rows = np.sort(rng.choice(n, sample, replace=False)) if sample and sample < n else np.arange(n)
    forest = RandomForestClassifier(n_estimators=trees, max_depth=max_depth,
                                    min_samples_leaf=min_samples_leaf, random_state=seed, n_jobs=jobs)
    forest.fit(data.X[rows], data.y[rows])
    return forest.feature_importances_


def rf_importance(features: FeatureInput, classes: Any, *, columns: Sequence[str] | None = None,
                  ignore_class: int | None = None, trees: int = 100, sample: int | None = 100_000,
                  max_depth: int | None = None, min_samples_leaf: int = 1, seed: int = 0,
                  jobs: int = 1, source: Any = None) -> Scores:
    """Random-forest (MDI) importance of every feature column; they sum to 1."""
    data = prepare(features, classes, columns, ignore_class, source)
    values = forest_importances(data, trees, sample, max_depth, min_samples_leaf, seed, jobs)
    return make_scores("rf", data, values, trees=trees, sample=sample, max_depth=max_depth,
                       min_samples_leaf=min_samples_leaf, seed=seed)
