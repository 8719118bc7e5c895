"""Per-cloud normalisation (thesis 2.4.10): statistics over a whole split, stored in the model,
applied by the workflow and by ``pcss predict`` alike."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from pcss.classic.apply import predict_cloud
from pcss.classic.data import chapter2_columns, point_set
from pcss.classic.jobs import evaluate_cell, train_cell
from pcss.classic.model_io import load_model
from pcss.classic.normalise import CloudStats, normalise
from pcss.datasets.tiling import tile_stream
from pcss.io import canonical
from pcss.io.parquet import read_parquet
from pcss.io.tiles import tile_paths


def test_split_statistics_are_those_of_the_untiled_cloud(tmp_path):
    rng = np.random.default_rng(0)
    n = 20_000
    cloud = canonical.make_table({"x": rng.uniform(0, 95, n), "y": rng.uniform(0, 60, n),
                                  "z": rng.uniform(0, 5, n), "class": rng.integers(0, 3, n).astype(np.int32)})
    tile_stream([cloud], tmp_path / "tiles", size=20.0, buffer=3.0)
    columns = chapter2_columns("r1", ["planarity", "height"])
    value = np.sin(np.arange(n) * 0.37) * 10 + 3     # a "feature" of each source point
    value[::9] = np.nan                               # undefined at this support
    feats, tiles = [], []
    for path in tile_paths(tmp_path / "tiles"):
        tile = read_parquet(path)
        index = tile.column("point_index").to_numpy()
        feats.append(pa.table({"planarity_r1": value[index].astype(np.float32),
                               "height": tile.column("z").to_numpy().astype(np.float32)}))
        tiles.append(tile)
    assert sum(t.num_rows for t in tiles) > n        # the buffers repeat points
    stats = point_set(feats, tiles, "r1", ["planarity", "height"]).stats
    whole = CloudStats.of(np.column_stack([value.astype(np.float32),
                                           cloud.column("z").to_numpy().astype(np.float32)]))
    assert stats.count.tolist() == whole.count.tolist() == [n - len(range(0, n, 9)), n]
    np.testing.assert_allclose(stats.mean, whole.mean, rtol=1e-12)
    np.testing.assert_allclose(stats.std, whole.std, rtol=1e-10)
    np.testing.assert_array_equal(stats.minimum, whole.minimum)
    assert columns == ["planarity_r1", "height"]


@pytest.fixture(scope="module")
def scene(als_scene):
    out, names, *areas = als_scene
    return out, names, *[(cloud, f, t) for cloud, f, t, _ in areas]


@pytest.mark.parametrize("mode", ["per_cloud_zscore", "per_cloud_minmax"])
def test_the_model_keeps_its_mode_and_predict_applies_it_to_the_cloud_it_labels(scene, mode):
    out, names, (_, train_f, train_t), (test_cloud, test_f, test_t) = scene
    model = out / f"lda_{mode}.pcssmodel"
    train_cell([train_f], [train_t], "r1.5", "lda", {}, names, model_path=model, sample=None,
               seed=0, normalisation=mode, run={"dataset": "synthetic_als"})
    saved = load_model(model)
    norm = saved.metadata["normalisation"]
    assert norm["mode"] == mode and list(norm["train_stats"]) == saved.feature_columns
    train_points = point_set([train_f], [train_t], "r1.5")
    assert norm["train_stats"]["height"]["mean"] == pytest.approx(float(train_points.stats.mean[9]))
    # the workflow's evaluation and pcss predict give the same labels on the same cloud
    doc = evaluate_cell(model, [test_f], [test_t], split="test_area1")
    # benchmarks/threshold_spread.py normalise (6 scenes x 1 / 2 threads): z-score 0.966 +- 0.036,
    # min-max 0.969 +- 0.035 (4.6 / 4.9 sd above 0.8); the majority class is 0.55-0.58.
    assert doc["config"]["normalisation"] == mode and doc["overall_accuracy"] > 0.8
    labels = predict_cloud(saved, test_cloud, fill="none", codes="index").class_index
    test = point_set([test_f], [test_t], "r1.5")
    X = normalise(test.X, mode, test.stats)
    own = saved.pipeline.predict(X)
    assert np.array_equal(labels[test.index], own)
    # a translated copy (z + 50 m) gets the same labels: the per-cloud scaling absorbs it
    moved = test_cloud.set_column(2, "z", pa.array(test_cloud.column("z").to_numpy() + 50.0))
    assert np.array_equal(predict_cloud(saved, moved, fill="none", codes="index").class_index, labels)


def test_train_fitted_scaling_does_not_absorb_a_shift(scene):
    out, names, (_, train_f, train_t), (test_cloud, _, _) = scene
    model = out / "lda_train.pcssmodel"
    train_cell([train_f], [train_t], "r1.5", "lda", {}, names, model_path=model, sample=None, seed=0,
               run={"dataset": "synthetic_als"})
    saved = load_model(model)
    assert saved.metadata["normalisation"] == {"mode": "train", "train_stats": None}
    moved = test_cloud.set_column(2, "z", pa.array(test_cloud.column("z").to_numpy() + 50.0))
    a = predict_cloud(saved, test_cloud, fill="none", codes="index").class_index
    b = predict_cloud(saved, moved, fill="none", codes="index").class_index
    # absolute height moved the labels (0.62 +- 0.03 of them, threshold_spread.py normalise;
    # a model blind to z moves none)
    assert np.mean(a != b) > 0.05
