"""`pcss predict MODEL IN OUT` on a LAS file the model never saw: every point gets a class.

A small synthetic ALS scene (pcss.datasets.synthetic): a random forest is trained on its train
area at R1.5 (the workflow's train step, ``pcss.classic.jobs.train_cell``), then the command
labels test_area1.las, a disjoint part of the scene.
"""

from __future__ import annotations

import argparse

import laspy
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss.io.units import unit_factor
from pcss.classic.cli import add_predict_parser
from pcss.classic.codes import las_codes
from pcss.classic.data import CHAPTER2_FEATURES, point_set
from pcss.classic.jobs import train_cell
from pcss.classic.model_io import load_model
from pcss.datasets.registry import load_dataset
from pcss.errors import ConfigError
from pcss.io import read


def _predict(argv):
    parser = argparse.ArgumentParser(prog="pcss")
    add_predict_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["predict", *argv])
    args.run(args)


def _classes(cloud, cmap):
    lookup, low = cmap.lookup()
    label = cloud.column("label").to_numpy().astype(np.int64)
    inside = (label - low >= 0) & (label - low < len(lookup))
    return np.where(inside, lookup[np.clip(label - low, 0, len(lookup) - 1)], -1)


def train_forest(als_scene, seed: int = 0):
    """A 20-tree forest trained on the scene's train area at R1.5, as the workflow's train step."""
    out, names, (_, features, tile, _), _ = als_scene
    ds = load_dataset("synthetic_als")
    model = out / f"rf_seed{seed}.pcssmodel"
    info = train_cell([features], [tile], "r1.5", "rf", {"n_estimators": 20}, names,
                      model_path=model, info_path=model.with_suffix(".json"), sample=20_000, seed=seed,
                      threads=2, las_codes=las_codes(ds, ds.class_map()), run={"dataset": "synthetic_als"})
    assert info["train_points"] > 1000
    return model


@pytest.fixture(scope="module")
def scene(als_scene):
    ds = load_dataset("synthetic_als")
    return als_scene[0], train_forest(als_scene), ds, ds.class_map()


def test_predict_writes_a_valid_las_with_a_class_for_every_point(scene, als_scene, tmp_path, capsys):
    out, model, ds, cmap = scene
    _, test_features, test_tile, _ = als_scene[3]
    source = out / "test_area1.las"
    target = tmp_path / "labelled.laz"
    _predict([str(model), str(source), str(target), "--threads", "2"])
    assert "points" in capsys.readouterr().out
    las = laspy.read(target)
    original = laspy.read(source)
    assert len(las.points) == len(original.points) > 1000
    np.testing.assert_allclose(las.x, original.x, atol=1e-3)
    codes = np.asarray(las.classification)
    # the LAS codes stored with the model: building 6, vegetation 5, ground 2; every point has one
    assert load_model(model).metadata["las_codes"] == [6, 5, 2]
    assert set(np.unique(codes)) <= {6, 5, 2}
    predicted = np.asarray(las["predicted"])
    assert predicted.sum() > 0.9 * len(codes)
    # the input's own classification is kept beside the prediction
    np.testing.assert_array_equal(np.asarray(las["label"]), np.asarray(original.classification))
    # the command applies the model as the workflow does: its labels on the points with features
    # are the model's own predictions there, whatever the forest learnt
    saved = load_model(model)
    test = point_set([test_features], [test_tile], "r1.5")
    lut = np.array([6, 5, 2])
    assert np.array_equal(codes[test.index], lut[saved.pipeline.predict(test.X)])
    truth = _classes(read(source), cmap)
    keep = truth >= 0
    # and they are right on most points. Measured (benchmarks/threshold_spread.py predict_cli, 6
    # scenes x 3 forest seeds x 1 / 2 threads): OA 0.964 +- 0.057, 0.843-0.992, the test's own
    # scene and seed giving the low 0.843 on two different CPUs (absolute height misleads some
    # forests on this area). Floor: mean - 4 sd = 0.74; the majority class is 0.55-0.58.
    assert np.mean(codes[keep] == lut[truth[keep]]) > 0.72


def test_fill_none_and_parquet_output_with_a_named_column(scene, tmp_path):
    out, model, _, _ = scene
    target = tmp_path / "labelled.parquet"
    _predict([str(model), str(out / "test_area2.las"), str(target), "--column", "prediction",
              "--codes", "index", "--fill", "none", "--threads", "2"])
    table = pq.read_table(target)
    pred = table.column("prediction").to_numpy()
    done = table.column("predicted").to_numpy().astype(bool)
    assert table.num_rows == read(out / "test_area2.las").num_rows
    assert set(np.unique(pred[done])) <= {0, 1, 2}
    assert (pred[~done] == -1).all()


def test_units_and_bad_options():
    assert unit_factor() == 1.0
    assert unit_factor("foot") == pytest.approx(0.3048)
    assert unit_factor("foot", to_metres=0.5) == 0.5
    with pytest.raises(ConfigError):
        unit_factor("furlong")
    with pytest.raises(ConfigError):
        unit_factor(to_metres=0)


def test_a_damaged_or_foreign_model_file_is_named_and_nothing_is_written(scene, tmp_path):
    out, model, _, _ = scene
    truncated = tmp_path / "truncated.pcssmodel"
    truncated.write_bytes(model.read_bytes()[:300])
    target = tmp_path / "labelled.laz"
    with pytest.raises(ConfigError, match="truncated.pcssmodel: not a readable model file"):
        _predict([str(truncated), str(out / "test_area1.las"), str(target)])
    with pytest.raises(ConfigError, match="missing.pcssmodel: cannot load the model"):
        _predict([str(tmp_path / "missing.pcssmodel"), str(out / "test_area1.las"), str(target)])
    assert not target.exists()


def test_las_codes_from_the_class_map():
    autzen = load_dataset("autzen")
    assert las_codes(autzen, autzen.class_map()) == [6, 5, 2]
    # Dublin City's labels are not LAS codes (a PLY export): the ASPRS codes of the names
    dublin = load_dataset("dublin_city")
    assert las_codes(dublin, dublin.class_map()) == [6, 5, 2]


def test_predict_on_autzen_in_feet(shared_data, tmp_path):
    """The real sample, in feet: --unit foot makes the features the model's (metres)."""
    from pcss.features import compute_features

    ds = load_dataset("autzen")
    cmap = ds.class_map()
    cloud = read(shared_data / "als" / "autzen_class.las")
    x = cloud.column("x").to_numpy()
    train = x < ds.parts("train")[0].region["xmax"]
    xyz = np.column_stack([cloud.column(c).to_numpy() for c in "xyz"])[train] * ds.to_metres
    features = pa.table(compute_features(xyz, "r1.5", list(CHAPTER2_FEATURES), threads=2))
    tile = pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                     "class": _classes(cloud, cmap)[train].astype(np.int32)})
    model = tmp_path / "rf.pcssmodel"
    train_cell([features], [tile], "r1.5", "rf", {"n_estimators": 20}, list(cmap.names),
               model_path=model, sample=20_000, seed=0, threads=2, las_codes=las_codes(ds, cmap))
    # the test part only: a file the model never saw
    from pcss import io

    test = io.with_metadata(cloud.filter(pa.array(~train)), io.metadata(cloud))

    source = tmp_path / "autzen_test.las"
    io.write(test, source, classification="label")
    target = tmp_path / "autzen_test_labelled.las"
    _predict([str(model), str(source), str(target), "--unit", "foot", "--threads", "2"])
    las = laspy.read(target)
    assert len(las.points) == test.num_rows
    codes = np.asarray(las.classification)
    truth = np.asarray(las["label"])
    keep = np.isin(truth, [2, 5, 6])
    assert set(np.unique(codes)) <= {2, 5, 6}
    assert np.mean(codes[keep] == truth[keep]) > 0.85
