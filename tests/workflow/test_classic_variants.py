"""Chapter 2's comparison variants in the workflow, on the real Autzen sample: an experiment with
height above ground and one with per-cloud scaling beside the default, their ground models, the
report's settings table, and `pcss predict` giving the workflow's labels on the same points."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from pcss.features.sets import read_feature_manifest
from pcss.io import canonical, write
from pcss.io.parquet import read_parquet
from pcss.io.tiles import core_mask
from pcss.results.predictions import read_predictions

REPO_ROOT = Path(__file__).resolve().parents[2]
SNAKEMAKE = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "--cores", "2"]
CONFIG = {
    "seed": 5,
    "datasets": {"autzen": {}},
    "features": {"autzen": ["r1-1.5"]},
    "classic": {
        "classifiers": {"lda": {}, "rf": {"n_estimators": 10}},
        "experiments": {"autzen": {
            "train": "train", "test": ["test"], "neighbourhood": "r1-1.5", "sample": 4000,
            "ground": {"max_window": 65},
            "variants": {"above_ground": {"height": "above_ground", "supports": [1.5], "classifiers": ["rf"]},
                         "per_cloud": {"normalisation": "per_cloud_zscore", "supports": [1]}},
        }},
        "importance": {"permutation": False},
    },
}


@pytest.fixture(scope="module")
def variant_run(tmp_path_factory, shared_data):
    workdir = tmp_path_factory.mktemp("variants")
    (workdir / "config.yaml").write_text(yaml.safe_dump(CONFIG))
    result = subprocess.run(SNAKEMAKE + ["--directory", str(workdir), "--configfile",
                                         str(workdir / "config.yaml")],
                            env={**os.environ, "PYTHONUNBUFFERED": "1"}, capture_output=True,
                            text=True, timeout=900)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    return workdir


@pytest.mark.slow
def test_variants_are_trained_reported_and_keep_their_ground(variant_run):
    out = variant_run / "results"
    for split in ("train", "test"):
        assert (out / "ground" / "autzen" / f"{split}.npz").is_file()
    doc = json.loads((out / "metrics" / "autzen+above_ground" / "test" / "r1.5" / "rf.json").read_text())
    assert doc["run"]["setting"] == "above_ground" and doc["run"]["setting_label"] == "height above ground"
    assert "height_above_ground" in doc["config"]["feature_columns"]
    zs = json.loads((out / "metrics" / "autzen+per_cloud" / "test" / "r1" / "lda.json").read_text())
    assert zs["config"]["normalisation"] == "per_cloud_zscore"
    report = out / "report" / "chapter2"
    for stem in ("settings_autzen_test", "table_2_6_autzen_test_above_ground",
                 "table_2_6_autzen_test_per_cloud", "points_autzen_test_per_cloud"):
        assert (report / f"{stem}.csv").stat().st_size > 0, stem
    with open(report / "settings_autzen_test.csv") as fh:
        rows = list(csv.reader(fh))
    settings = {r[0] for r in rows[1:]}
    assert {"default", "height above ground", "per-cloud z-score"} <= settings, rows
    with open(report / "table_2_6_autzen_test_above_ground.csv") as fh:
        assert "RF thesis" in fh.readline()     # the thesis values beside the variant's


@pytest.mark.slow
def test_predict_gives_the_workflows_labels_on_the_same_points(variant_run, tmp_path, monkeypatch):
    """The test split's core points written as one cloud: `pcss predict` fits that cloud's ground
    (as the workflow fitted the split's) and must give the predictions the workflow wrote."""
    monkeypatch.chdir(variant_run)      # the manifest's paths are relative to the run's folder
    out = variant_run / "results"
    _, tiles = read_feature_manifest(out / "features" / "autzen" / "test" / "r1-1.5" / "manifest.json")
    parts = []
    for path in tiles:
        tile = read_parquet(path)
        offset = np.asarray(canonical.metadata(tile).get("offset") or [0, 0, 0], float)
        core = core_mask(tile)
        parts.append(np.column_stack([tile.column(c).to_numpy()[core] for c in "xyz"]) + offset)
    xyz = np.concatenate(parts)
    cloud = canonical.make_table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]})
    write(cloud, tmp_path / "test.parquet")
    model = out / "models" / "autzen+above_ground" / "r1.5" / "rf.pcssmodel"
    result = subprocess.run([sys.executable, "-m", "pcss.cli", "predict", str(model),
                             str(tmp_path / "test.parquet"), str(tmp_path / "labelled.parquet"),
                             "--fill", "none", "--codes", "index"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-3000:]
    labelled = read_parquet(tmp_path / "labelled.parquet").column("class").to_numpy()
    workflow, _ = read_predictions(out / "predictions" / "autzen+above_ground" / "test" / "r1.5" / "rf.parquet")
    scored = workflow >= 0
    assert scored.mean() > 0.5
    assert np.array_equal(labelled[scored], workflow[scored])
