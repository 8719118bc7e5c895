"""Loading a model file executes nothing: a crafted pickle or a skops archive naming a callable
is refused before anything in it is built, naming the file."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest
import skops.io

from pcss.classic.classifiers import ORDER, build_classifier, fit_model
from pcss.classic.model_io import load_model, save_model


class _Plant:
    """Unpickling this creates a file: what a hostile model file would do."""

    def __init__(self, target):
        self.target = target

    def __reduce__(self):
        return (os.system, (f"touch {self.target}",))


def test_a_crafted_pickle_creates_nothing(tmp_path):
    planted = tmp_path / "planted"
    for name in ("model.skops", "model.joblib"):
        path = tmp_path / name
        path.write_bytes(pickle.dumps({"format": "pcss-classic-model", "pipeline": _Plant(planted)}))
        with pytest.raises(ValueError, match=f"{name}: not a readable model file .*older joblib"):
            load_model(path)
        assert not planted.exists()


def test_a_skops_archive_naming_a_callable_is_refused(tmp_path):
    planted = tmp_path / "planted"
    path = tmp_path / "model.skops"
    skops.io.dump({"header": "{}", "pipeline": os.system}, path)
    with pytest.raises(ValueError, match=r"model.skops: refused: the file holds types pcss does not trust"):
        load_model(path)
    assert not planted.exists()


@pytest.mark.parametrize("name", ORDER)
def test_each_classifier_round_trips_through_the_safe_format(name, tmp_path):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(300, 3)).astype(np.float32)
    y = (X[:, 0] > 0).astype(int) + (X[:, 1] > 0)
    model = build_classifier(name, {"max_iter": 30} if name == "mlp" else None, seed=0)
    fit_model(model, X, y)
    saved = load_model(save_model(tmp_path / "m.skops", model, ["a_r1", "b_r1", "height"], ["p", "q", "r"],
                                  {"normalisation": {"mode": "train", "train_stats": None}}))
    np.testing.assert_array_equal(saved.pipeline.predict(X), model.predict(X))
    assert saved.metadata["normalisation"]["mode"] == "train"
