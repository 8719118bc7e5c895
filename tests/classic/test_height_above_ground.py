"""The height-above-ground variant: trained, evaluated and applied by pcss predict alike, and
blind to the terrain's elevation."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from pcss.classic.apply import predict_cloud
from pcss.classic.data import CHAPTER2_FEATURES, point_set
from pcss.classic.jobs import evaluate_cell, train_cell
from pcss.classic.model_io import load_model
from pcss.features.ground import GroundSettings, fit_ground

HAG = [n if n != "height" else "height_above_ground" for n in CHAPTER2_FEATURES]


@pytest.fixture(scope="module")
def scene(als_scene):
    out, names, *areas = als_scene
    settings = GroundSettings(max_window=20.0)
    return out, names, *[(cloud, f, t, fit_ground(xyz, settings)) for cloud, f, t, xyz in areas]


def test_workflow_and_predict_agree_and_a_raised_copy_gets_the_same_labels(scene):
    out, names, (_, train_f, train_t, train_g), (cloud, test_f, test_t, test_g) = scene
    model = out / "rf_hag.pcssmodel"
    train_cell([train_f], [train_t], "r1.5", "rf", {"n_estimators": 20}, names, model_path=model,
               sample=None, seed=0, feature_names=HAG, ground=train_g,
               ground_settings={"max_window": 20.0}, run={"dataset": "synthetic_als"})
    saved = load_model(model)
    assert "height_above_ground" in saved.feature_columns and "height" not in saved.feature_columns
    assert saved.metadata["ground"] == {"max_window": 20.0}
    doc = evaluate_cell(model, [test_f], [test_t], split="test_area1", ground=test_g)
    # benchmarks/threshold_spread.py height_above_ground (6 scenes x 3 seeds x 1 / 2 threads):
    # 0.994 +- 0.0015, 62 sd above 0.9; the majority class is 0.55-0.58 of the points.
    assert doc["overall_accuracy"] > 0.9
    # pcss predict fits the cloud's own ground with the model's settings: the same labels
    labels = predict_cloud(saved, cloud, fill="none", codes="index").class_index
    test = point_set([test_f], [test_t], "r1.5", HAG, ground=test_g)
    assert np.array_equal(labels[test.index], saved.pipeline.predict(test.X))
    moved = cloud.set_column(2, "z", pa.array(cloud.column("z").to_numpy() + 50.0))
    assert np.array_equal(predict_cloud(saved, moved, fill="none", codes="index").class_index, labels)


def test_without_its_ground_model_the_column_is_missing(scene):
    _, _, (_, train_f, train_t, _), _ = scene
    from pcss.errors import CloudFormatError

    with pytest.raises(CloudFormatError, match="height_above_ground"):
        point_set([train_f], [train_t], "r1.5", HAG)
