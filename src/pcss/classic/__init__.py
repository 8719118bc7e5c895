"""Chapter 2: eight scikit-learn classifiers on per-scale geometric features.

    from pcss.classic import build_classifier, fit_model, predict, point_set, training_set
    train = training_set(train_features, train_tiles, "r1.5", size=970_000, seed=42)
    test = point_set(test_features, test_tiles, "r1.5")
    model = build_classifier("rf", {"n_estimators": 100}, threads=4, seed=42)
    train_s = fit_model(model, train.X, train.y, threads=4)
    pred, test_s = predict(model, test.X, threads=4)

or all of that plus the metrics document in one call: ``train_and_evaluate(train, test, "rf",
class_names, params, threads=4, seed=42, run={...})``.
"""

from pcss.classic.classifiers import (CLASSIFIERS, ORDER, ClassifierSpec, build_classifier,
                                      canonical_name, fit_model, predict)
from pcss.classic.data import CHAPTER2_FEATURES, PointSet, point_set, sample, scale_columns, scale_name
from pcss.classic.experiment import (THESIS_TRAIN_SAMPLE, CellResult, train_and_evaluate,
                                     training_set)
from pcss.classic.importance import rf_importance, write_importance_json
from pcss.classic.model_io import SavedModel, load_model, save_model

__all__ = ["CHAPTER2_FEATURES", "CLASSIFIERS", "ORDER", "THESIS_TRAIN_SAMPLE", "CellResult",
           "ClassifierSpec", "PointSet", "SavedModel", "train_and_evaluate", "training_set",
           "build_classifier", "canonical_name", "fit_model", "load_model", "point_set", "predict",
           "rf_importance", "sample", "save_model", "scale_columns", "scale_name",
           "write_importance_json"]
