"""Chapter 2 in the workflow: a tiny grid on the real Autzen sample, run to completion, then a
changed hyper-parameter of one classifier reruns only that classifier's jobs (``snakemake -n``).

The grid: Autzen (the registry's spatial split), supports R1 and R1.5, RF and LDA, 4,000
training points. After the run, changing RF's n_estimators must schedule exactly RF's two
train and two evaluate jobs, the two importance jobs (RF is the importance classifier) and the
tables and figures that read them; changing LDA's solver the same without importance; and
nothing of the conversion, features or the other classifier.
"""

from __future__ import annotations

import copy
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]


SNAKEMAKE = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "--cores", "2"]

CONFIG = {
    "seed": 3,
    "datasets": {"autzen": {}},
    "features": {"autzen": ["r1-1.5"]},
    "classic": {
        "classifiers": {"lda": {}, "rf": {"n_estimators": 10}},
        "experiments": {"autzen": {"train": "train", "test": ["test"], "neighbourhood": "r1-1.5",
                                   "sample": 4000}},
        "importance": {"n_repeats": 2, "sample_size": 2000},
    },
}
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
        by_rule.setdefault(rule, []).append(wildcards)
    expected_rules = {"train_classic", "evaluate_classic", "chapter2_table", "chapter2_figure", "all"}
    if importance:
        expected_rules.add("importance_classic")
    assert set(by_rule) == expected_rules, by_rule
    # that classifier's jobs, at both supports, and no other classifier's
    for rule in ("train_classic", "evaluate_classic"):
        assert sorted((w["classifier"], w["scale"]) for w in by_rule[rule]) == \
            [(classifier, "r1"), (classifier, "r1.5")]
    if importance:
        assert sorted(w["scale"] for w in by_rule["importance_classic"]) == ["r1", "r1.5"]
    # the tables that read its metrics: every table here; the figures: the area's, and the
    # importance figures only when the importance classifier changed
    assert {w["stem"] for w in by_rule["chapter2_table"]} == TABLES
    figures = AREA_FIGURES | (IMPORTANCE_FIGURES if importance else set())
    assert {w["stem"] for w in by_rule["chapter2_figure"]} == figures
