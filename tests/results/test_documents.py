"""The result contract: neutral run keys, versioned documents, readers that name the file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pcss.errors import CloudFormatError
from pcss.results.importance import importance_document, read_importance, write_importance
from pcss.results.metrics import metrics_json, read_metrics
from pcss.results.predictions import read_predictions, write_predictions
from pcss.results.ranking import ranked, read_scores, read_selections, write_scores, write_selections
from pcss.results.run import KEYS, run_keys, run_of


def test_run_keys_are_neutral_and_labels_default_to_ids():
    run = run_keys("range", "segunet3d", "xyz+features", "semanticposs", "test",
                   method_label="SegUNet3D", epochs=3)
    assert list(run)[:7] == list(KEYS[:7]) and run["epochs"] == 3 and "setting" not in run
    varied = run_keys("classic", "rf", "r1", "autzen", "test", setting="per_cloud")
    assert list(varied)[:len(KEYS)] == list(KEYS) and varied["setting_label"] == "per_cloud"
    assert run_of({"run": {"stage": "points", "method": "randla", "variant": "T1",
                           "dataset": "toronto3d"}})["variant_label"] == "T1"
    with pytest.raises(ValueError, match=r"run lacks key\(s\) \['stage'"):
        run_of({"run": {"dataset": "x", "scale": "r1", "classifier": "rf"}}, "old.json")


def test_metrics_of_another_family_and_old_versions(tmp_path):
    run = run_keys("range", "unet", "xyz", "rellis3d", "test", method_label="U-Net")
    doc = metrics_json(tmp_path / "m.json", np.eye(3, dtype=int), ["a", "b", "c"], run=run)
    assert read_metrics(tmp_path / "m.json") == doc and doc["overall_accuracy"] == 1.0
    old = {**doc, "format_version": 1}
    (tmp_path / "old.json").write_text(json.dumps(old))
    with pytest.raises(ValueError, match="old.json: metrics format version 1"):
        read_metrics(tmp_path / "old.json")


def test_importance_predictions_and_ranking_documents(tmp_path):
    run = run_keys("classic", "rf", "r1", "autzen", method_label="RF", variant_label="R1")
    doc = importance_document(run, {"columns": ["planarity_r1"], "features": ["planarity"],
                                    "impurity": {"planarity_r1": 1.0}})
    write_importance(tmp_path / "i.json", doc)
    assert read_importance(tmp_path / "i.json")["run"]["variant_label"] == "R1"
    write_predictions(tmp_path / "p.parquet", np.array([0, -1, 2]), {**run, "class_names": ["a"]})
    pred, meta = read_predictions(tmp_path / "p.parquet")
    assert pred.tolist() == [0, -1, 2] and meta["method"] == "rf"
    with pytest.raises(CloudFormatError, match="i.json: not a readable predictions file"):
        read_predictions(tmp_path / "i.json")
    write_scores(tmp_path / "s.json", {"ig": {"a": 0.5, "b": 0.7}})
    assert read_scores(tmp_path / "s.json") == {"ig": {"a": 0.5, "b": 0.7}}
    assert ranked({"a": 0.5, "c": 0.7, "b": 0.7}) == [("b", 0.7), ("c", 0.7), ("a", 0.5)]
    with pytest.raises(CloudFormatError, match="s.json: not a pcss-selection document"):
        read_selections(tmp_path / "s.json")
    sel = {"ig": {"method": "ig", "mode": "top", "selected": ["b"], "threshold": 0.6,
                  "ranked": [["b", 0.7], ["a", 0.5]]}}
    write_selections(tmp_path / "sel.json", sel)
    assert read_selections(tmp_path / "sel.json")["ig"]["ranked"] == [("b", 0.7), ("a", 0.5)]
