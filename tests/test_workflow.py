"""The demo workflow end to end, in a temporary working directory."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pcss.config import REPO_ROOT

SNAKEMAKE = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "--cores", "2"]


def _run(args, workdir):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.run(SNAKEMAKE + ["--directory", str(workdir)] + args, env=env,
                          capture_output=True, text=True, timeout=1500)


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory, shared_data):
    workdir = tmp_path_factory.mktemp("demo")
    result = _run([], workdir)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    return workdir


@pytest.mark.slow
def test_demo_writes_the_summary(demo_run):
    with open(demo_run / "results" / "summary" / "points_per_class.csv") as fh:
        rows = list(csv.DictReader(fh))
    datasets = {r["dataset"] for r in rows}
    assert datasets == {"synthetic_als", "synthetic_mls", "synthetic_frames", "autzen", "oakland_sample",
                        "rellis3d_sample", "semantickitti_sample"}
    autzen = sum(int(r["points"]) for r in rows if r["dataset"] == "autzen")
    assert autzen == 110_000
    assert {r["split"] for r in rows if r["dataset"] == "synthetic_als"} == {"train", "test_area1", "test_area2"}


@pytest.mark.slow
def test_second_run_has_nothing_to_do(demo_run):
    result = _run(["-n"], demo_run)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Nothing to be done" in result.stdout + result.stderr


@pytest.mark.slow
def test_a_typo_in_the_config_stops_the_run_naming_the_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((REPO_ROOT / "config" / "config.yaml").read_text() + "\nsede: 3\n")
    result = _run(["-n", "--configfile", str(bad)], tmp_path)
    assert result.returncode != 0
    assert "sede" in result.stdout + result.stderr
