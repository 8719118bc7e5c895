"""RF importance: impurity ranks the informative column first, permutation agrees."""

from __future__ import annotations

import numpy as np
import pytest

from pcss.classic import build_classifier, fit_model, forest_importance


def test_forest_importance_finds_the_informative_feature():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(800, 3)).astype(np.float32)
    y = (X[:, 1] > 0).astype(int) + (X[:, 1] > 1).astype(int)   # only column 1 matters
    model = build_classifier("rf", {"n_estimators": 20}, seed=0)
    fit_model(model, X[:600], y[:600])
    cols = ["planarity_r1", "verticality_r1", "height"]
    imp = forest_importance(model, cols, X[600:], y[600:], n_repeats=3, sample_size=150, seed=0)
    # first for every data / forest seed and thread count (threshold_spread.py forest_importance)
    assert imp["ranked_impurity"][0] == "verticality_r1"
    assert imp["ranked_permutation"][0] == "verticality_r1"
    assert sum(imp["impurity"].values()) == pytest.approx(1.0)
    assert imp["sample_size"] == 150 and imp["n_repeats"] == 3
    again = forest_importance(model, cols, X[600:], y[600:], n_repeats=3, sample_size=150, seed=0)
    assert again["permutation"] == imp["permutation"]               # seeded


def test_importance_needs_a_forest():
    model = build_classifier("lda")
    fit_model(model, np.random.default_rng(0).normal(size=(30, 2)), np.arange(30) % 2)
    with pytest.raises(ValueError, match="no impurity-based feature importances"):
        forest_importance(model, ["a", "b"])
