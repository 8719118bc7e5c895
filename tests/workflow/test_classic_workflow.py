"""Chapter 2 in the workflow: a tiny grid on the real Autzen sample, run once to completion, with two
comparison variants beside the default (height above ground; per-cloud scaling). Then:

- the grid's metrics, models, tables and figures, and the variants' (their ground models, the
  report's settings table);
- a changed hyper-parameter of one classifier reruns only that classifier's jobs (``snakemake -n``):
  changing RF's n_estimators schedules RF's train_evaluate_classic jobs (the default's, which
  trains at R1 and R1.5, and the variants' that use RF), the importance jobs (RF is the importance classifier) and
  the report jobs that read them (Autzen's, and Table 2.9's); changing LDA's solver the same
  without importance;
  nothing of the conversion, features, ground models or the other classifier;
- ``pcss predict`` with a variant's model gives the workflow's labels on the same points;
- the validation that chooses the setting the thesis tables show reads the training split
  only, and the tables' captions say what it chose (both variants run on part of the grid
  only, so the default is shown).

The grid: Autzen (the registry's spatial split), supports R1 and R1.5, RF and LDA, 4,000
training points (one run for all of this: it is the suite's second-longest).
"""

from __future__ import annotations

import copy
import csv
import json
import os
import re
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
    "seed": 3,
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
        "importance": {"n_repeats": 2, "sample_size": 2000},
    },
}
# which (experiment, support) runs each classifier: the default at both supports, the variants at theirs
RUNS = {"rf": {("autzen", "r1"), ("autzen", "r1.5"), ("autzen+above_ground", "r1.5"), ("autzen+per_cloud", "r1")},
        "lda": {("autzen", "r1"), ("autzen", "r1.5"), ("autzen+per_cloud", "r1")}}
TABLES = {"table_2_6_autzen_test", "table_2_8_autzen_test", "table_2_9", "points_autzen_test"}
AREA_FIGURES = {"figure_2_15_autzen_test", "figure_2_10_2_11_autzen_test"}
IMPORTANCE_FIGURES = {"figure_2_16_autzen", "figure_2_16_autzen_permutation"}


def _snakemake(workdir: Path, config: dict, *args: str) -> subprocess.CompletedProcess:
    path = workdir / f"config_{abs(hash(json.dumps(config, sort_keys=True)))}.yaml"
    path.write_text(yaml.safe_dump(config))
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.run(SNAKEMAKE + ["--directory", str(workdir), "--configfile", str(path), *args],
                          env=env, capture_output=True, text=True, timeout=900)


def _planned(result: subprocess.CompletedProcess) -> list[tuple[str, dict]]:
    """(rule, wildcards) of every job a dry run lists."""
    jobs, rule = [], None
    for line in (result.stdout + result.stderr).splitlines():
        m = re.match(r"^(?:local)?rule (\w+):$", line.strip())
        if m:
            rule = m.group(1)
            jobs.append((rule, {}))
            continue
        m = re.match(r"^wildcards: (.*)$", line.strip())
        if m and jobs:
            jobs[-1][1].update(dict(kv.split("=", 1) for kv in m.group(1).split(", ")))
    return jobs


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory, shared_data):
    workdir = tmp_path_factory.mktemp("ml")
    result = _snakemake(workdir, CONFIG)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    return workdir


@pytest.mark.slow
def test_the_grid_writes_metrics_models_tables_and_figures(grid_run):
    out = grid_run / "results"
    for scale in ("r1", "r1.5"):
        for clf in ("lda", "rf"):
            doc = json.loads((out / "metrics" / "autzen" / "test" / scale / f"{clf}.json").read_text())
            assert doc["run"] == {**doc["run"], "stage": "classic", "dataset": "autzen",
                                  "split": "test", "variant": scale, "method": clf}
            assert doc["train_seconds"] > 0 and doc["test_seconds"] >= 0
            assert doc["dropped"]["undefined_features"] > 0            # reported, not hidden
            assert doc["dropped"]["train_not_sampled"] > 0
            assert (out / "models" / "autzen" / scale / f"{clf}.pcssmodel").is_file()
        imp = json.loads((out / "importance" / "autzen" / f"{scale}.json").read_text())
        assert imp["ranked_impurity"] and imp["permutation"]
    report = out / "report" / "chapter2"
    for stem in TABLES:
        for ext in ("csv", "md", "tex"):
            assert (report / f"{stem}.{ext}").stat().st_size > 0
    for stem in AREA_FIGURES | IMPORTANCE_FIGURES:
        assert (report / f"{stem}.png").stat().st_size > 0


@pytest.mark.slow
def test_an_unchanged_config_has_nothing_to_do(grid_run):
    result = _snakemake(grid_run, CONFIG, "-n")
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Nothing to be done" in result.stdout + result.stderr


def _rerun_after(workdir: Path, classifier: str, params: dict) -> list[tuple[str, dict]]:
    config = copy.deepcopy(CONFIG)
    config["classic"]["classifiers"][classifier] = params
    result = _snakemake(workdir, config, "-n")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return _planned(result)


@pytest.mark.slow
@pytest.mark.parametrize("classifier, params, importance", [
    ("rf", {"n_estimators": 12}, True),
    ("lda", {"solver": "lsqr"}, False),
])
def test_one_changed_hyper_parameter_reruns_only_its_classifier(grid_run, classifier, params, importance):
    jobs = _rerun_after(grid_run, classifier, params)
    by_rule: dict[str, list[dict]] = {}
    for rule, wildcards in jobs:
        # one train_evaluate_classic rule per layout (supports, test splits) of the experiments
        by_rule.setdefault("train_evaluate_classic" if rule.startswith("train_evaluate_classic") else rule,
                           []).append(wildcards)
    # the report: Autzen's job (all its tables and figures) and the one of Table 2.9 (every dataset)
    expected_rules = {"train_evaluate_classic", "chapter2_report_autzen", "chapter2_report", "all"}
    if importance:   # RF is also the classifier that chooses the setting on the validation block
        expected_rules |= {"importance_classic", "choose_classic"}
    assert set(by_rule) == expected_rules, by_rule
    # that classifier's jobs, one per experiment that runs it (each at all its supports), no other's
    cells = by_rule["train_evaluate_classic"]
    assert {w["classifier"] for w in cells} == {classifier}
    assert sorted(w["experiment"] for w in cells) == sorted({x for x, _ in RUNS[classifier]})
    if importance:
        # one job for the shown experiment's forests at both supports
        assert [w["experiment"] for w in by_rule["importance_classic"]] == ["autzen"]


@pytest.mark.slow
def test_variants_are_trained_reported_and_keep_their_ground(grid_run):
    out = grid_run / "results"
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


def _inputs(result: subprocess.CompletedProcess, rule: str) -> list[list[str]]:
    """The input files of each job of ``rule`` that a dry run lists."""
    jobs, current = [], None
    for line in (result.stdout + result.stderr).splitlines():
        m = re.match(r"^(?:local)?rule (\w+):$", line.strip())
        if m:
            current = m.group(1)
        elif current == rule and line.strip().startswith("input:"):
            jobs.append(line.strip().removeprefix("input:").strip().split(", "))
    return jobs


@pytest.mark.slow
def test_the_choice_reads_the_training_split_only_and_the_tables_read_the_choice(tmp_path, shared_data):
    result = _snakemake(tmp_path, CONFIG, "-n", "--forceall")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert _inputs(result, "choose_classic") == [["results/features/autzen/train/r1-1.5/manifest.json"]]
    # the choice is read by Autzen's report job (its OA, F1, precision / recall, top-down and
    # importance items) and by Table 2.9's; which items follow it is pcss.report.chapter2's
    # follows_choice, and the captions below say what each shows
    for rule in ("chapter2_report_autzen", "chapter2_report"):
        assert any("results/choice/autzen.json" in i for i in _inputs(result, rule)), rule


@pytest.mark.slow
def test_the_tables_say_which_setting_they_show_and_what_chose_it(grid_run):
    out = grid_run / "results"
    choice = json.loads((out / "choice" / "autzen.json").read_text())
    assert choice["validation"]["split"] == "train" and choice["validation"]["buffer_m"] == 3.0
    assert [(c["setting"], c["eligible"]) for c in choice["candidates"]] == [
        (None, True), ("above_ground", False), ("per_cloud", False)]
    assert choice["chosen"]["setting"] is None and choice["run"]["variant"] == "r1"
    caption = (out / "report" / "chapter2" / "table_2_6_autzen_test.md").read_text().splitlines()[0]
    assert "Setting shown: train-fitted scaling, absolute z, the only one this run trains on the whole " \
           "grid (validation OA" in caption
    assert "on a validation block of the training split, train (the far 20 % along its main axis, 3 m " \
           "buffer; RF at R1))." in caption


@pytest.mark.slow
def test_predict_gives_the_workflows_labels_on_the_same_points(grid_run, tmp_path, monkeypatch):
    """The test split's core points written as one cloud: `pcss predict` fits that cloud's ground
    (as the workflow fitted the split's) and must give the predictions the workflow wrote."""
    monkeypatch.chdir(grid_run)      # the manifest's paths are relative to the run's folder
    out = grid_run / "results"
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
