"""The eight classifiers: built from config, fitted, predicting; config errors; save / load."""

from __future__ import annotations

import numpy as np
import pytest

from pcss.classic import (CLASSIFIERS, ORDER, build_classifier, canonical_name, fit_model,
                          load_model, predict, save_model)
from pcss.errors import ConfigError


def make_blobs(seed: int = 0):
    """Three well separated Gaussian classes in 5 dimensions, features on different scales."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(0, 4, (3, 5))
    y = np.repeat(np.arange(3), 200)
    X = (centres[y] + rng.normal(0, 1, (600, 5))) * [1, 10, 100, 0.1, 1]
    order = rng.permutation(600)
    return X[order].astype(np.float32), y[order]


@pytest.fixture(scope="module")
def blobs():
    return make_blobs()


def fit_on_blobs(name: str, X, y, seed: int = 3):
    """Fit on the first 400 points, predict the other 200: (model, predictions, fit s, predict s)."""
    params = {"mlp": {"hidden_layer_sizes": [16], "max_iter": 500}, "rf": {"n_estimators": 20}}
    model = build_classifier(name, params.get(name), threads=1, seed=seed)
    seconds = fit_model(model, X[:400], y[:400])
    pred, test_seconds = predict(model, X[400:], batch_size=64)   # several batches
    return model, pred, seconds, test_seconds


def test_registry_has_the_thesis_eight_in_table_order():
    assert ORDER == ("lda", "rf", "gnb", "lr", "mlp", "dt", "svm", "knn")
    assert [CLASSIFIERS[n].label for n in ORDER] == ["LDA", "RF", "GNB", "LR", "MLP", "DT", "SGD", "KNN"]


@pytest.mark.parametrize("name", ORDER)
def test_each_classifier_fits_and_beats_chance(name, blobs):
    X, y = blobs
    model, pred, seconds, test_seconds = fit_on_blobs(name, X, y)
    assert [s for s, _ in model.steps] == ["scale", "clf"]
    assert seconds > 0 and test_seconds >= 0
    assert pred.dtype == np.int64 and pred.shape == (200,)
    # benchmarks/threshold_spread.py classifiers_blobs (4 blob seeds x 1 / 2 threads): 0.995-1.0
    # for every classifier (RF 0.998 +- 0.003, DT 0.996 +- 0.002, SGD 0.999 +- 0.002, the rest
    # always 1.0); chance is 1/3.
    assert (pred == y[400:]).mean() > 0.9


def test_thesis_choices_in_defaults():
    svm = build_classifier("sgd")[-1]                      # alias of svm
    assert type(svm).__name__ == "SGDClassifier" and svm.loss == "hinge"
    knn = build_classifier("knn", threads=3)[-1]
    assert knn.weights == "distance" and knn.n_jobs == 3
    rf = build_classifier("Random_Forest", {"n_estimators": 7}, threads=2, seed=11)[-1]
    assert (rf.n_estimators, rf.n_jobs, rf.random_state) == (7, 2, 11)


def test_unknown_classifier_is_a_config_error_naming_it():
    with pytest.raises(ConfigError, match="unknown classifier 'xgboost'"):
        build_classifier("xgboost")
    with pytest.raises(ConfigError, match="unknown classifier"):
        canonical_name("svc")


def test_unknown_parameter_is_a_config_error_naming_it():
    with pytest.raises(ConfigError, match=r"classifier 'rf': unknown parameter\(s\) \['n_trees'\]"):
        build_classifier("rf", {"n_trees": 10})
    with pytest.raises(ConfigError, match="n_jobs"):
        build_classifier("knn", {"n_jobs": 4})


def test_bad_parameter_value_is_a_config_error_before_fit():
    with pytest.raises(ConfigError, match="n_neighbors"):
        build_classifier("knn", {"n_neighbors": 0})
    with pytest.raises(ConfigError, match="loss"):
        build_classifier("svm", {"loss": "hingee"})


@pytest.mark.parametrize("name", ["rf", "knn", "mlp"])
def test_save_load_round_trip_predicts_identically(name, blobs, tmp_path):
    X, y = blobs
    model = build_classifier(name, {"rf": {"n_estimators": 10}}.get(name), seed=0)
    fit_model(model, X[:300], y[:300])
    columns = ["planarity_r1", "linearity_r1", "verticality_r1.5", "height", "roughness_r3"]
    path = save_model(tmp_path / "model.pcssmodel", model, columns, ["building", "vegetation", "ground"],
                      {"dataset": "blobs", "seed": 0})
    saved = load_model(path)
    assert saved.feature_columns == columns
    assert saved.class_names == ["building", "vegetation", "ground"]
    assert saved.neighbourhoods == ["r1-1.5-3"]           # what `pcss predict` must compute
    assert saved.features == ["planarity", "linearity", "verticality", "height", "roughness"]
    assert saved.metadata == {"dataset": "blobs", "seed": 0}
    np.testing.assert_array_equal(predict(saved.pipeline, X[300:])[0], predict(model, X[300:])[0])


def test_save_model_checks_columns_and_load_rejects_other_files(blobs, tmp_path):
    X, y = blobs
    model = build_classifier("lda")
    fit_model(model, X, y)
    with pytest.raises(ValueError, match="fitted on 5 features, 2 column names"):
        save_model(tmp_path / "m.pcssmodel", model, ["a", "b"], ["x", "y", "z"])
    columns = [f"{name}_k100" for name in ("linearity", "planarity", "sphericity", "verticality", "omnivariance")]
    path = save_model(tmp_path / "m.pcssmodel", model, columns, ["x", "y", "z"], neighbourhoods="k100-d0.5")
    assert load_model(path).neighbourhoods == ["k100-d0.5"]
    import joblib
    joblib.dump({"something": "else"}, tmp_path / "other.pcssmodel")
    with pytest.raises(ValueError, match="not a pcss classic model"):
        load_model(tmp_path / "other.pcssmodel")
