"""RF importance: impurity ranks the informative column first, permutation agrees; JSON written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pcss.classic import build_classifier, fit_model, rf_importance, write_importance_json


def test_rf_importance_finds_the_informative_feature(tmp_path):
    rng = np.random.default_rng(1)
    X = rng.normal(size=(800, 3)).astype(np.float32)
    y = (X[:, 1] > 0).astype(int) + (X[:, 1] > 1).astype(int)   # only column 1 matters
    model = build_classifier("rf", {"n_estimators": 20}, seed=0)
    fit_model(model, X[:600], y[:600])
    cols = ["planarity_r1", "verticality_r1", "height"]
    imp = rf_importance(model, cols, X[600:], y[600:], n_repeats=3, sample_size=150, seed=0, scale="r1")
    assert imp["ranked_impurity"][0] == "verticality_r1"
    assert imp["ranked_permutation"][0] == "verticality_r1"
    assert sum(imp["impurity"].values()) == pytest.approx(1.0)
    assert imp["sample_size"] == 150 and imp["n_repeats"] == 3
    again = rf_importance(model, cols, X[600:], y[600:], n_repeats=3, sample_size=150, seed=0)
    assert again["permutation"] == imp["permutation"]               # seeded
    path = write_importance_json(tmp_path / "imp.json", [imp])
    assert json.loads(path.read_text())[0]["scale"] == "r1"


def test_importance_needs_a_forest():
    model = build_classifier("lda")
    fit_model(model, np.random.default_rng(0).normal(size=(30, 2)), np.arange(30) % 2)
    with pytest.raises(ValueError, match="no impurity-based feature importances"):
        rf_importance(model, ["a", "b"])
