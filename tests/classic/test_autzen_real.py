"""A classifier beating chance on real data: Autzen (PDAL's ALS sample), the registry's split.

Measured with this exact setup (RF, 30 trees, seed 0, 20,000 training points sampled per
support, 2 threads): OA 90.70 / 91.67 / 90.49 / 89.91 % at R1 / R1.5 / R2 / R3 against a
training-majority baseline of 56.05 / 50.10 / 48.81 / 48.23 %. Over seeds
(benchmarks/threshold_spread.py autzen_rf, 4 sample / forest seeds x 1 / 2 threads) the best
support's OA is 0.9168 +- 0.0012 and its margin over the majority 0.4158 +- 0.0012: the floors
below lie 30 and 54 sd from them.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from pcss.classic import build_classifier, fit_model, point_set, predict, training_set
from pcss.datasets.registry import load_dataset
from pcss.io import read

OA_FLOOR = 0.88          # measured 0.9167 (R1.5)
MARGIN_FLOOR = 0.35      # measured 0.4157 above the majority baseline


def load_autzen(shared_data):
    """Features at R1-R3, the train and test tiles (split at the registry's cut), class names."""
    from pcss.features import compute_features

    ds = load_dataset("autzen")
    cut = ds.parts("test")[0].region["xmin"]
    assert ds.parts("train")[0].region["xmax"] == cut          # one spatial cut, native feet
    cloud = read(shared_data / "als" / "autzen_class.las")
    x_native = cloud.column("x").to_numpy()
    lookup, low = ds.class_map().lookup()
    label = cloud.column("label").to_numpy()
    cls = np.where(label - low < len(lookup), lookup[np.clip(label - low, 0, len(lookup) - 1)], -1)
    xyz = np.column_stack([cloud.column(c).to_numpy() for c in "xyz"]) * ds.to_metres
    features = pa.table(compute_features(xyz, "r1-1.5-2-3", threads=2))

    def tile(core):
        return pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                         "class": cls.astype(np.int32), "core": core.astype(np.uint8)})

    return features, tile(x_native < cut), tile(x_native >= cut), list(ds.class_map().names)


@pytest.fixture(scope="module")
def autzen(shared_data):
    return load_autzen(shared_data)


def test_random_forest_beats_the_majority_baseline_on_autzen(autzen):
    features, train_tile, test_tile, names = autzen
    assert names == ["building", "vegetation", "ground"]
    results = {}
    for scale in ("r1", "r1.5", "r2", "r3"):
        train = training_set([features], [train_tile], scale, size=20_000, seed=0)
        test = point_set([features], [test_tile], scale)
        assert train.dropped["ignored"] == 1954 and test.dropped["ignored"] == 1545   # ASPRS class 1
        model = build_classifier("rf", {"n_estimators": 30}, threads=2, seed=0)
        assert fit_model(model, train.X, train.y, threads=2) > 0
        pred, _ = predict(model, test.X, threads=2)
        baseline = float(np.mean(test.y == np.bincount(train.y).argmax()))
        results[scale] = (float(np.mean(pred == test.y)), baseline)
    best = max(results, key=lambda s: results[s][0])
    oa, baseline = results[best]
    assert oa >= OA_FLOOR, results
    assert oa - baseline >= MARGIN_FLOOR, results
