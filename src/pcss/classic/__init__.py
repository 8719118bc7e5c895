"""Chapter 2: eight scikit-learn classifiers on per-scale geometric features.

    from pcss.classic import build_classifier, fit_model, predict, point_set, training_set
    train = training_set(train_features, train_tiles, "r1.5", size=970_000, seed=42)
    test = point_set(test_features, test_tiles, "r1.5")
    model = build_classifier("rf", {"n_estimators": 100}, threads=4, seed=42)
    train_s = fit_model(model, train.X, train.y, threads=4)
    pred, test_s = predict(model, test.X, threads=4)

The workflow's steps, each writing its model or result document: ``pcss.classic.jobs``
(``train_cell``, ``evaluate_cell``, ``importance_cell``); the run config's grid:
``pcss.classic.plan.ClassicPlan``.
"""

from pcss.classic.classifiers import (CLASSIFIERS, ORDER, ClassifierSpec, build_classifier,
                                      canonical_name, fit_model, predict)
from pcss.classic.data import (CHAPTER2_FEATURES, THESIS_TRAIN_SAMPLE, PointSet, chapter2_columns,
                               point_set, sample, training_set)
from pcss.classic.importance import forest_importance
from pcss.classic.model_io import SavedModel, load_model, save_model

__all__ = ["CHAPTER2_FEATURES", "CLASSIFIERS", "ORDER", "THESIS_TRAIN_SAMPLE", "ClassifierSpec",
           "PointSet", "SavedModel", "build_classifier", "canonical_name", "chapter2_columns",
           "fit_model", "forest_importance", "load_model", "point_set", "predict", "sample",
           "save_model", "training_set"]
