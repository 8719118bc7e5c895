"""train_and_evaluate: one experiment cell from point sets to a metrics document."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from pcss.classic import THESIS_TRAIN_SAMPLE, point_set, train_and_evaluate, training_set


def _pair(n, seed):
    rng = np.random.default_rng(seed)
    cls = rng.integers(0, 3, n)
    cls[:10] = -1
    feats = {"planarity_r2": (cls + rng.normal(0, 0.2, n)).astype(np.float32),
             "linearity_r2": rng.normal(size=n).astype(np.float32)}
    feats["planarity_r2"][10:15] = np.nan
    tile = pa.table({"x": rng.random(n), "y": rng.random(n), "z": cls + rng.normal(0, 0.2, n),
                     "class": cls.astype(np.int32), "core": np.ones(n, np.uint8)})
    return pa.table(feats), tile


def test_train_and_evaluate_builds_the_metrics_document():
    assert THESIS_TRAIN_SAMPLE == 970_000
    f, t = _pair(600, 0)
    train = training_set([f], [t], 2, size=300, seed=1, feature_names=["planarity", "linearity", "height"])
    ft, tt = _pair(400, 1)
    test = point_set([ft], [tt], "r2", ["planarity", "linearity", "height"])
    cell = train_and_evaluate(train, test, "lda", ["a", "b", "c"], threads=1, seed=0,
                              run={"dataset": "toy", "test_area": "east"})
    doc = cell.metrics
    assert doc["run"] == {"classifier": "lda", "scale": "r2", "train_points": 300,
                          "test_points": 385, "dataset": "toy", "test_area": "east"}
    assert doc["dropped"]["ignored"] == 10 and doc["dropped"]["undefined_features"] == 5
    assert doc["dropped"]["train_not_sampled"] == 600 - 15 - 300
    assert doc["config"]["feature_columns"] == ["planarity_r2", "linearity_r2", "height"]
    assert doc["overall_accuracy"] > 0.9 and cell.prediction.shape == (385,)
