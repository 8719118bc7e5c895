"""A classic model's header.json is input (issue 24): bounded before it is parsed, checked against
its schema, and its feature columns must be ones its neighbourhoods give; a refusal names the file
and the key, before the pipeline is read."""

from __future__ import annotations

import json
import re
import zipfile

import numpy as np
import pytest

from pcss.classic.classifiers import build_classifier, fit_model
from pcss.classic.model_io import HEADER, PIPELINE, load_model, save_model

COLUMNS = ["planarity_r1", "linearity_r1", "height"]


@pytest.fixture
def good(tmp_path):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(120, 3))
    model = build_classifier("lda", None, seed=0)
    fit_model(model, X, (X[:, 0] > 0).astype(int))
    return save_model(tmp_path / "good.pcssmodel", model, COLUMNS, ["a", "b"],
                      {"las_codes": [2, 6], "ground": {"cell": 1.0}, "normalisation": {"mode": "train"}})


def _with_header(good, path, text: str):
    with zipfile.ZipFile(good) as zf:
        payload = zf.read(PIPELINE)
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr(HEADER, text)
        zf.writestr(PIPELINE, payload)
    return path


def _header(good) -> dict:
    with zipfile.ZipFile(good) as zf:
        return json.loads(zf.read(HEADER))


def _refused(path, *words):
    with pytest.raises(ValueError) as caught:
        load_model(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: "), message
    for word in words:
        assert re.search(word, message), message


def test_the_writers_header_loads(good):
    saved = load_model(good)
    assert saved.neighbourhoods == ["r1"] and saved.metadata["las_codes"] == [2, 6]


def test_a_deeply_nested_header_is_refused_naming_where(good, tmp_path):
    """json.loads raised RecursionError on this."""
    text = json.dumps({**_header(good), "metadata": {"notes": "@"}}).replace('"@"', "[" * 50_000 + "]" * 50_000)
    _refused(_with_header(good, tmp_path / "deep.pcssmodel", text), "nested", "metadata/notes")


def test_feature_columns_its_neighbourhoods_cannot_give_are_named_with_them(good, tmp_path):
    header = {**_header(good), "neighbourhoods": ["r2"]}
    _refused(_with_header(good, tmp_path / "r2.pcssmodel", json.dumps(header)),
             r"feature_columns \['planarity_r1', 'linearity_r1'\]", r"neighbourhoods \['r2'\]")


@pytest.mark.parametrize("change, words", [
    ({"neighbourhoods": ["k1000000000-d0.5"]}, ["neighbourhoods", "10000 neighbours"]),
    ({"neighbourhoods": ["r0"]}, ["neighbourhoods", "positive"]),
    ({"class_names": []}, ["class_names"]),
    ({"feature_columns": [1, 2]}, ["feature_columns/0"]),
    ({"surprise": 1}, ["surprise"]),
    ({"metadata": {"ground": {"cell": 1.0, "window": 3}}}, ["metadata/ground", "window"]),
    ({"metadata": {"ground": {"cell": 0}}}, ["metadata/ground/cell"]),
    ({"metadata": {"las_codes": [2, 600]}}, ["metadata/las_codes/1"]),
    ({"metadata": {"las_codes": [2]}}, ["metadata/las_codes", "class_names"]),
    ({"metadata": {"normalisation": {"mode": "magic"}}}, ["metadata/normalisation/mode"]),
    # each raised a ValueError traceback in pcss predict, or was taken as it came
    ({"features": ["wibble", "planarity", "linearity", "height"]}, ["features", "unknown feature 'wibble'"]),
    ({"feature_columns": ["wibble_r1", "linearity_r1", "height"]},
     [r"feature_columns \['wibble_r1'\] are not among the columns of its features"]),
    ({"feature_columns": ["planarity_r1", "planarity_r1", "height"]}, ["feature_columns", "non-unique"]),
    ({"class_names": ["a", "a"]}, ["class_names", "non-unique"]),
    ({"metadata": {"normalisation": {"mode": "train", "train_stats": {"mean": "x"}}}},
     ["metadata/normalisation/train_stats/mean"]),
    ({"metadata": {"normalisation": {"mode": "train", "train_stats": {
        "height": {"count": 3, "mean": 1.0, "std": -1.0, "min": 0.0, "max": 2.0}}}}},
     ["metadata/normalisation/train_stats/height/std"]),
])
def test_a_bad_header_is_refused_naming_the_key(good, tmp_path, change, words):
    header = {**_header(good), **change}
    _refused(_with_header(good, tmp_path / "bad.pcssmodel", json.dumps(header)), *words)


def test_a_header_given_twice_in_the_archive_is_refused(good, tmp_path):
    """zipfile reads the last of two members of one name, another tool the first."""
    path = tmp_path / "twice.pcssmodel"
    with zipfile.ZipFile(good) as zf:
        members = {name: zf.read(name) for name in zf.namelist()}
    with zipfile.ZipFile(path, "w") as zf, pytest.warns(UserWarning, match="Duplicate name"):
        zf.writestr(HEADER, json.dumps({**_header(good), "class_names": ["x", "y"]}))
        for name, data in members.items():
            zf.writestr(name, data)
    _refused(path, f"{HEADER} 2 times")


def test_pcss_predict_names_the_model_file_and_the_key(good, tmp_path, capsys):
    """The refusal is one `pcss: error:` line (exit 2), before the cloud is read."""
    from pcss.cli import main

    bad = _with_header(good, tmp_path / "bad.pcssmodel", json.dumps({**_header(good), "features": ["wibble"]}))
    cloud = tmp_path / "cloud.parquet"
    cloud.write_bytes(b"never read")
    assert main(["predict", str(bad), str(cloud), str(tmp_path / "out.parquet")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"pcss: error: {bad}: ") and "features" in err and "Traceback" not in err, err
