"""A model file executes nothing when it is loaded (pcss.classic.model_io, format 2).

Every crafted file here would create ``marker`` if its pickle were run; none may.
"""

from __future__ import annotations

import json
import logging
import os
import pickle
import re
import subprocess
import warnings
import zipfile

import numpy as np
import pytest

from pcss.classic.classifiers import ORDER, build_classifier, fit_model, predict
from pcss.classic.model_io import FORMAT_VERSION, HEADER, PIPELINE, load_model, save_model

COLUMNS = ["planarity_r1", "linearity_r1", "height"]
NAMES = ["building", "vegetation", "ground"]


class _Call:
    """Pickles as ``func(*args)``: what a crafted file makes unpickling do."""

    def __init__(self, func, *args):
        self.func, self.args = func, args

    def __reduce__(self):
        return self.func, self.args


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(240, 3)).astype(np.float32)
    return X, (X[:, 0] > 0).astype(int) + (X[:, 1] > 0.5)


def _fitted(data, name, params=None):
    model = build_classifier(name, params, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")            # the MLP's convergence warning on tiny data
        fit_model(model, *data)
    return model


@pytest.fixture
def good(data, tmp_path):
    return save_model(tmp_path / "good.pcssmodel", _fitted(data, "lda"), COLUMNS, NAMES)


def _with_pipeline(good, path, payload: bytes, header: dict | None = None):
    """``good``'s archive with the pipeline entry (and the header) replaced."""
    with zipfile.ZipFile(good) as zf:
        text = zf.read(HEADER).decode() if header is None else json.dumps(header)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(HEADER, text)
        zf.writestr(PIPELINE, payload)
    return path


def _payloads(marker):
    from numpy.random import _pickle

    return {
        "posix.system": _Call(os.system, f"touch {marker}"),
        "subprocess.call": _Call(subprocess.call, ["touch", str(marker)]),
        "builtins.exec": _Call(exec, f"open({str(marker)!r}, 'w').close()"),
        "logging.FileHandler": _Call(logging.FileHandler, str(marker)),    # a class outside the list
        # an allowed helper that calls what it is given still reaches only allowed names
        "posix.system ": _Call(getattr(_pickle, "__randomstate_ctor"), f"touch {marker}", os.system),
    }


@pytest.mark.parametrize("refused", ["posix.system", "subprocess.call", "builtins.exec",
                                     "logging.FileHandler", "posix.system "])
def test_a_crafted_pipeline_creates_nothing_and_is_refused_naming_the_file(good, tmp_path, refused):
    marker = tmp_path / "marker"
    path = _with_pipeline(good, tmp_path / "crafted.pcssmodel",
                          pickle.dumps(_payloads(marker)[refused], protocol=5))
    with pytest.raises(ValueError, match=f"{re.escape(str(path))}: .*names {refused.strip()}, .*refused"):
        load_model(path)
    assert not marker.exists()


def test_a_crafted_object_deep_inside_a_real_pipeline_creates_nothing(data, good, tmp_path):
    marker = tmp_path / "marker"
    model = _fitted(data, "rf", {"n_estimators": 3})
    model[-1].estimators_[1].extra = _Call(os.system, f"touch {marker}")
    path = _with_pipeline(good, tmp_path / "deep.pcssmodel", pickle.dumps(model, protocol=5))
    with pytest.raises(ValueError, match=f"{re.escape(str(path))}: .*posix.system"):
        load_model(path)
    assert not marker.exists()


@pytest.mark.parametrize("compress", [0, 3])
def test_a_format_1_joblib_file_is_refused_unopened(tmp_path, compress):
    import joblib

    marker = tmp_path / "marker"
    path = tmp_path / "old.joblib"
    joblib.dump({"format": "pcss-classic-model", "format_version": 1,
                 "pipeline": _Call(os.system, f"touch {marker}")}, path, compress=compress)
    with pytest.raises(ValueError, match=f"{re.escape(str(path))}: .*format 1.*not unpickled.*retrain"):
        load_model(path)
    assert not marker.exists()


@pytest.mark.parametrize("name, params", [(n, {"rf": {"n_estimators": 5}}.get(n)) for n in ORDER]
                         + [("knn", {"algorithm": "ball_tree"}), ("svm", {"loss": "log_loss"}),
                            ("mlp", {"solver": "sgd"})])
def test_each_classifier_round_trips_and_predicts_identically(data, tmp_path, name, params):
    X, _ = data
    model = _fitted(data, name, params)
    meta = {"las_codes": [6, 5, 2], "normalisation": {"mode": "per_cloud_zscore", "train_stats": {
        "height": {"count": 240, "mean": 0.5, "std": 1.0, "min": float("-inf"), "max": 3.0}}}}
    path = save_model(tmp_path / f"{name}.pcssmodel", model, COLUMNS, NAMES, meta)
    with zipfile.ZipFile(path) as zf:                 # format 2: an archive with a JSON header
        header = json.loads(zf.read(HEADER))
    assert header["format_version"] == FORMAT_VERSION == 2
    saved = load_model(path)
    assert saved.metadata["las_codes"] == [6, 5, 2]
    assert saved.metadata["normalisation"]["train_stats"]["height"]["min"] is None   # JSON-safe
    assert (saved.feature_columns, saved.class_names, saved.neighbourhoods) == (COLUMNS, NAMES, ["r1"])
    np.testing.assert_array_equal(predict(saved.pipeline, X)[0], predict(model, X)[0])


def test_damaged_foreign_and_newer_files_are_refused_naming_the_file(good, tmp_path):
    truncated = tmp_path / "truncated.pcssmodel"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    las = tmp_path / "cloud.pcssmodel"
    las.write_bytes(b"LASF" + bytes(range(223)))
    with zipfile.ZipFile(good) as zf:
        header = json.loads(zf.read(HEADER))
        payload = zf.read(PIPELINE)
    newer = _with_pipeline(good, tmp_path / "newer.pcssmodel", payload,
                           {**header, "format_version": FORMAT_VERSION + 1})
    for path, says in ((truncated, "not a readable model file \\(a damaged or truncated archive"),
                       (las, "not a readable model file: not a pcss classic model file \\(a LAS/LAZ file\\)"),
                       (newer, f"model format version {FORMAT_VERSION + 1} is newer than this pcss reads")):
        with pytest.raises(ValueError, match=f"{re.escape(str(path))}: {says}"):
            load_model(path)


def test_a_tree_whose_nodes_point_outside_it_is_refused(data, tmp_path):
    model = _fitted(data, "dt")
    tree = model[-1].tree_
    state = tree.__getstate__()
    state["nodes"]["left_child"][0] = 10 ** 6       # prediction would read far outside the tree
    tree.__setstate__(state)
    path = save_model(tmp_path / "dt.pcssmodel", model, COLUMNS, NAMES)
    with pytest.raises(ValueError, match=f"{re.escape(str(path))}: .*points outside the tree"):
        load_model(path)


def test_saving_refuses_a_type_that_loading_would_refuse(data, tmp_path):
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import FunctionTransformer

    model = _fitted(data, "lda")
    odd = Pipeline([("log", FunctionTransformer(np.abs)), *model.steps]).fit(*data)
    with pytest.raises(ValueError, match="FunctionTransformer"):
        save_model(tmp_path / "odd.pcssmodel", odd, COLUMNS, NAMES)
    assert not (tmp_path / "odd.pcssmodel").exists()
