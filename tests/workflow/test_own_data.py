"""docs/own-data.md's worked example, end to end, so that the guide cannot rot: a folder of
labelled LAS files (made here) becomes the dataset entry config/own_data/datasets/my_survey.yaml;
one command trains the eight classifiers and writes the report; `pcss predict` labels a file."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pcss.datasets import synthetic
from pcss.io import read

REPO_ROOT = Path(__file__).resolve().parents[2]
CLASSIFIERS = ("lda", "rf", "gnb", "lr", "mlp", "dt", "svm", "knn")


@pytest.fixture(scope="module")
def own_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("own_data")
    scene = synthetic.generate_als(synthetic.AlsConfig(length=120, width=60, density=8), 3, tmp / "scene")
    survey = tmp / "my_survey"
    for folder, name, src in (("train", "west.las", scene[0]), ("test", "middle.las", scene[1]),
                              ("test", "east.las", scene[2])):
        (survey / folder).mkdir(parents=True, exist_ok=True)
        shutil.copy(src, survey / folder / name)
    work = tmp / "work"
    shutil.copytree(REPO_ROOT / "config" / "own_data", work / "config" / "own_data")
    env = {**{k: v for k, v in os.environ.items() if not k.startswith("PCSS_")}, "MY_SURVEY": str(survey)}
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "--cores", "2",
           "--configfile", "config/own_data/config.yaml"]
    result = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=1200)
    assert result.returncode == 0, result.stderr[-4000:]
    return work, survey, env


@pytest.mark.slow
def test_one_command_trains_the_classifiers_and_writes_the_report(own_run):
    work, _, _ = own_run
    results = work / "results"
    oa = {}
    for scale in ("r1", "r2"):
        for clf in CLASSIFIERS:
            doc = json.loads((results / "metrics" / "my_survey" / "test" / scale / f"{clf}.json").read_text())
            assert doc["run"]["dataset"] == "my_survey" and doc["class_names"] == ["building", "vegetation", "ground"]
            oa[scale, clf] = doc["overall_accuracy"]
    # benchmarks/threshold_spread.py own_data_rf (the same scene sizes, 2 scenes x 3 seeds x 1 / 2
    # threads, in process): 0.930 +- 0.065, 0.819-0.974, against a majority class of 0.54-0.55 of
    # the test points (the east area's higher ground misleads some forests). 0.65: 4.3 sd below.
    assert oa["r2", "rf"] > 0.65, oa
    report = results / "report" / "chapter2"
    for stem in ("oa_my_survey_test", "f1_my_survey_test", "points_my_survey_test"):
        assert (report / f"{stem}.md").read_text().strip()
    for stem in ("prf_my_survey_test", "topdown_my_survey_test", "figure_2_16_my_survey"):
        assert (report / f"{stem}.png").stat().st_size > 0


@pytest.mark.slow
def test_pcss_predict_labels_a_new_file_with_the_trained_model(own_run, tmp_path):
    work, survey, env = own_run
    model = work / "results" / "models" / "my_survey" / "r2" / "rf.pcssmodel"
    out = tmp_path / "labelled.las"
    result = subprocess.run([sys.executable, "-m", "pcss.cli", "predict", str(model),
                             str(survey / "test" / "east.las"), str(out)],
                            env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    labelled, truth = read(out), read(survey / "test" / "east.las")
    assert labelled.num_rows == truth.num_rows
    predicted = labelled.column("class").to_numpy()
    native = truth.column("label").to_numpy()
    scored = np.isin(native, [2, 3, 5, 6])            # the classes the three-class map keeps
    grouped = np.select([native == 6, np.isin(native, [5]), np.isin(native, [2, 3])], [6, 5, 2], -1)
    assert np.mean(predicted[scored] == grouped[scored]) > 0.85
