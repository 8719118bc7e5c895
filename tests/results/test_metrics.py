"""pcss.results.metrics against confusion matrices worked out by hand."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pcss
from pcss.results.metrics import confusion_matrix, metrics_json, read_metrics, scores
from pcss.results.run import run_keys


def test_confusion_matrix_rows_are_truth_and_ignore_is_left_out():
    truth = [0, 0, 0, 1, 1, 2, -1, -1]
    pred = [0, 1, 0, 1, 1, 0, 2, 0]     # the two ignored points' predictions do not count
    cm = confusion_matrix(truth, pred, 3)
    assert cm.tolist() == [[2, 1, 0],
                           [0, 2, 0],
                           [1, 0, 0]]


def test_prediction_outside_the_classes_is_an_error_not_a_miss():
    with pytest.raises(ValueError, match=r"prediction holds class id\(s\) \[3\]"):
        confusion_matrix([0, 1], [0, 3], 3)
    with pytest.raises(ValueError, match="differ in length"):
        confusion_matrix([0, 1], [0], 3)


def test_scores_of_a_hand_computed_matrix():
    # truth:     building 10, vegetation 5, ground 5
    cm = np.array([[8, 2, 0],
                   [1, 3, 1],
                   [0, 0, 5]])
    s = scores(cm)
    assert s["overall_accuracy"] == pytest.approx(16 / 20)
    assert s["precision"] == pytest.approx([8 / 9, 3 / 5, 5 / 6])
    assert s["recall"] == pytest.approx([8 / 10, 3 / 5, 5 / 5])
    # F1 = 2TP / (2TP + FP + FN): building 16 / (16 + 1 + 2)
    assert s["f1"] == pytest.approx([16 / 19, 6 / 10, 10 / 11])
    assert s["iou"] == pytest.approx([8 / 11, 3 / 7, 5 / 6])
    assert s["mean_iou"] == pytest.approx((8 / 11 + 3 / 7 + 5 / 6) / 3)
    assert s["mean_accuracy"] == pytest.approx((0.8 + 0.6 + 1.0) / 3)
    # F1 in counts equals 2PR / (P + R)
    p, r = s["precision"], s["recall"]
    assert s["f1"] == pytest.approx(2 * p * r / (p + r))


def test_class_absent_from_predictions_and_class_absent_from_truth():
    # class 1 is in the truth (3 points) but never predicted; class 2 is in neither.
    cm = np.array([[4, 0, 0],
                   [3, 0, 0],
                   [0, 0, 0]])
    s = scores(cm)
    assert s["overall_accuracy"] == pytest.approx(4 / 7)
    assert s["precision"][0] == pytest.approx(4 / 7)
    assert math.isnan(s["precision"][1])          # 0 / 0: never predicted
    assert s["recall"][1] == 0.0                  # missed entirely
    assert s["f1"][1] == 0.0 and s["iou"][1] == 0.0
    assert all(math.isnan(s[k][2]) for k in ("precision", "recall", "f1", "iou"))
    # means skip the undefined entries: mIoU over classes 0, 1; mean precision over class 0
    assert s["mean_iou"] == pytest.approx((4 / 7 + 0) / 2)
    assert s["mean_accuracy"] == pytest.approx((1.0 + 0.0) / 2)
    assert s["mean_precision"] == pytest.approx(4 / 7)
    assert s["absent_from_predictions"].tolist() == [1]
    assert s["absent_from_truth"].tolist() == [2]


def test_empty_matrix_has_no_scores():
    s = scores(np.zeros((2, 2), int))
    assert math.isnan(s["overall_accuracy"]) and math.isnan(s["mean_iou"])


def test_metrics_json_document(tmp_path):
    cm = confusion_matrix([0, 0, 1, 1, -1], [0, 1, 0, 0, 1], 3)
    path = tmp_path / "m" / "metrics.json"
    doc = metrics_json(path, cm, ["building", "vegetation", "ground"], train_seconds=1.25,
                       test_seconds=0.5, dropped={"ignored": 1, "undefined_features": 7},
                       config={"classifier": "rf", "params": {"n_estimators": 10}},
                       run=run_keys("classic", "rf", "r1", "autzen", "test", method_label="RF"))
    on_disk = json.loads(path.read_text())        # strict JSON: NaN written as null
    assert on_disk == doc == read_metrics(path)
    assert doc["confusion_matrix"] == [[1, 1, 0], [2, 0, 0], [0, 0, 0]]
    assert doc["pcss_version"] == pcss.__version__
    assert doc["overall_accuracy"] == pytest.approx(0.25)
    assert doc["per_class"]["vegetation"]["precision"] == 0.0
    assert doc["per_class"]["ground"]["precision"] is None
    assert doc["per_class"]["building"]["support"] == 2
    assert doc["absent_from_truth"] == ["ground"]
    assert doc["dropped"] == {"ignored": 1, "undefined_features": 7}
    assert doc["run"]["variant"] == "r1" and doc["run"]["variant_label"] == "r1"
    assert doc["run"]["method_label"] == "RF" and doc["train_seconds"] == 1.25
    assert doc["format_version"] == 2
    assert not list(path.parent.glob(".*tmp*"))    # no temp file left behind


def test_read_metrics_rejects_other_json(tmp_path):
    path = tmp_path / "x.json"
    path.write_text('{"a": 1}')
    with pytest.raises(ValueError, match="not a pcss metrics file"):
        read_metrics(path)
