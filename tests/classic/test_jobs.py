"""The workflow's Chapter 2 steps as library calls: train, evaluate, importance, predictions."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss.classic.jobs import evaluate_cell, importance_cell, train_and_evaluate, train_cell
from pcss.classic.model_io import load_model
from pcss.report.chapter2 import points_table
from pcss.results.importance import read_importance, write_importance
from pcss.results.metrics import read_metrics
from pcss.results.predictions import core_points, read_predictions

FEATURES = ["planarity", "linearity", "height"]
NAMES = ["building", "vegetation", "ground"]


def _split(tmp_path, name, n, seed, nan_every=7, buffer_every=5):
    """Two tiles of a separable 3-class problem: planarity carries the class."""
    rng = np.random.default_rng(seed)
    tiles, feats = [], []
    for t in range(2):
        cls = rng.integers(0, 3, n).astype(np.int32)
        cls[::11] = -1                                          # ignored points
        core = (np.arange(n) % buffer_every != 0).astype(np.uint8)   # every 5th is buffer
        plan = (cls.clip(0) + rng.normal(0, 0.1, n)).astype(np.float32)
        plan[::nan_every] = np.nan                              # undefined at this support
        tile = pa.table({"x": rng.uniform(0, 50, n) + 100 * t, "y": rng.uniform(0, 50, n),
                         "z": rng.uniform(0, 10, n), "class": cls, "core": core})
        ftab = pa.table({"planarity_r1": plan,
                         "linearity_r1": rng.normal(0, 1, n).astype(np.float32),
                         "height": tile.column("z").to_numpy().astype(np.float32)})
        tp, fp = tmp_path / f"{name}_t{t}.parquet", tmp_path / f"{name}_f{t}.parquet"
        pq.write_table(tile, tp)
        pq.write_table(ftab, fp)
        tiles.append(str(tp))
        feats.append(str(fp))
    return feats, tiles


@pytest.fixture()
def trained(tmp_path):
    feats, tiles = _split(tmp_path, "train", 600, 0)
    info = train_cell(feats, tiles, "r1", "rf", {"n_estimators": 10}, NAMES,
                      model_path=tmp_path / "rf.pcssmodel", info_path=tmp_path / "rf.json",
                      sample=300, seed=1, threads=1, feature_names=FEATURES, las_codes=[6, 5, 2],
                      run={"dataset": "toy", "train_split": "train"})
    return tmp_path, info


def test_train_cell_saves_model_and_info(trained):
    tmp_path, info = trained
    saved = load_model(tmp_path / "rf.pcssmodel")
    assert saved.feature_columns == ["planarity_r1", "linearity_r1", "height"]
    assert saved.neighbourhoods == ["r1"] and saved.class_names == NAMES
    assert saved.metadata["las_codes"] == [6, 5, 2] and saved.metadata["train_seconds"] > 0
    on_disk = json.loads((tmp_path / "rf.json").read_text())
    assert on_disk["train_points"] == info["train_points"] == 300
    assert on_disk["dropped"]["undefined_features"] > 0 and on_disk["dropped"]["not_sampled"] > 0
    assert sum(on_disk["class_counts"].values()) == 300


def test_evaluate_cell_metrics_and_aligned_predictions(trained):
    tmp_path, _ = trained
    feats, tiles = _split(tmp_path, "test", 400, 5)
    doc = evaluate_cell(tmp_path / "rf.pcssmodel", feats, tiles, metrics_path=tmp_path / "m.json",
                        predictions_path=tmp_path / "p.parquet", threads=1, split="test")
    assert read_metrics(tmp_path / "m.json") == doc
    assert doc["run"] == {"stage": "classic", "method": "rf", "method_label": "RF",
                          "variant": "r1", "variant_label": "R1", "dataset": "toy",
                          "split": "test", "train_split": "train"}
    assert doc["train_points"] == 300
    # benchmarks/threshold_spread.py classic_jobs (4 data / forest seeds x 1 / 2 threads):
    # 0.998 +- 0.002 against a majority class of about 0.36; planarity ranked first every time
    assert doc["overall_accuracy"] > 0.9
    # dropped counts: test and training, by reason; the train seconds come from the model
    core = 2 * sum(1 for i in range(400) if i % 5)
    assert doc["dropped"]["non_core"] == 2 * 400 - core
    assert doc["points"] + doc["dropped"]["ignored"] + doc["dropped"]["undefined_features"] == core
    assert doc["dropped"]["train_not_sampled"] > 0 and doc["train_seconds"] > 0
    pred, meta = read_predictions(tmp_path / "p.parquet")
    xy, truth = core_points(tiles)
    assert len(pred) == len(truth) == core
    evaluated = pred >= 0
    assert evaluated.sum() == doc["points"]
    assert (truth[evaluated] >= 0).all()                   # ignored points are never evaluated
    assert np.mean(pred[evaluated] == truth[evaluated]) == pytest.approx(doc["overall_accuracy"])
    assert xy[:, 0].max() > 100                             # both tiles, in tile order


def _confusion(doc):
    return doc["confusion_matrix"], doc["overall_accuracy"], doc["points"]


def test_one_job_trains_every_support_and_scores_every_test_as_separate_calls_do(tmp_path):
    """train_and_evaluate (the workflow's one job per experiment and classifier) writes, per
    support, the model and info that train_cell writes alone, and per test split the metrics and
    predictions of evaluate_cell on that model: the same documents, timings aside."""
    train = _split(tmp_path, "train", 600, 0)
    tests = {"a": _split(tmp_path, "a", 400, 5), "b": _split(tmp_path, "b", 300, 6, nan_every=5)}
    options = dict(sample=300, seed=1, feature_names=FEATURES, las_codes=[6, 5, 2],
                   run={"dataset": "toy", "train_split": "train"})
    cells = [{"scale": "r1", "model": str(tmp_path / "job.pcssmodel"), "info": str(tmp_path / "job.json"),
              "tests": [{"split": t, "metrics": str(tmp_path / f"job_{t}.json"),
                         "predictions": str(tmp_path / f"job_{t}.parquet")} for t in tests]}]
    docs = train_and_evaluate(cells, train, tests, "rf", {"n_estimators": 10}, NAMES, threads=1, **options)
    assert [d["run"]["split"] for d in docs] == ["a", "b"]

    alone = train_cell(*train, "r1", "rf", {"n_estimators": 10}, NAMES, model_path=tmp_path / "alone.pcssmodel",
                       threads=1, **options)
    job_info = json.loads((tmp_path / "job.json").read_text())
    for key in ("train_points", "class_counts", "dropped", "feature_columns", "normalisation", "estimator"):
        assert job_info[key] == alone[key], key
    for split, doc in zip(tests, docs):
        ref = evaluate_cell(tmp_path / "alone.pcssmodel", *tests[split], split=split, threads=1,
                            predictions_path=tmp_path / f"alone_{split}.parquet")
        assert _confusion(doc) == _confusion(ref) and doc["dropped"] == ref["dropped"]
        assert read_metrics(tmp_path / f"job_{split}.json") == doc
        job_pred, alone_pred = (read_predictions(tmp_path / f"{w}_{split}.parquet")[0] for w in ("job", "alone"))
        assert len(job_pred) > 0 and np.array_equal(job_pred, alone_pred)


def test_importance_cell(trained):
    tmp_path, _ = trained
    test = _split(tmp_path, "test", 400, 5)
    doc = importance_cell(tmp_path / "rf.pcssmodel", [test, test], splits=["test", "test"],
                          n_repeats=2, sample_size=200, seed=0)
    assert doc["ranked_impurity"][0] == "planarity_r1"
    assert doc["ranked_permutation"][0] == "planarity_r1"
    assert doc["sample_size"] == 200 and doc["run"]["variant"] == "r1"
    assert doc["features"] == ["planarity", "linearity", "height"]
    write_importance(tmp_path / "imp.json", doc)
    assert read_importance(tmp_path / "imp.json") == json.loads(json.dumps(doc))


def test_training_without_defined_points_names_the_support(tmp_path):
    feats, tiles = _split(tmp_path, "train", 50, 0, nan_every=1)
    with pytest.raises(ValueError, match="r1.*supports"):
        train_cell(feats, tiles, "r1", "lda", {}, NAMES, model_path=tmp_path / "m.pcssmodel",
                   sample=None, seed=0, feature_names=FEATURES, run={"dataset": "toy"})


def test_points_table_counts_what_each_support_dropped(trained):
    tmp_path, _ = trained
    feats, tiles = _split(tmp_path, "train", 600, 0)
    train_cell(feats, tiles, "r1", "lda", {}, NAMES, model_path=tmp_path / "lda.pcssmodel",
               sample=300, seed=1, feature_names=FEATURES, run={"dataset": "toy"})
    test = _split(tmp_path, "test", 400, 5)
    docs = [evaluate_cell(tmp_path / f"{c}.pcssmodel", *test, split="test")
            for c in ("rf", "lda")]
    df = points_table(docs)
    assert list(df.index) == ["R1"]
    row = df.loc["R1"]
    assert row["test evaluated"] == docs[0]["points"]
    assert row["test dropped (undefined)"] == docs[0]["dropped"]["undefined_features"] > 0
    assert row["train sample"] == 300
    assert row["train labelled"] == 300 + docs[0]["dropped"]["train_not_sampled"] \
        + docs[0]["dropped"]["train_undefined_features"]
