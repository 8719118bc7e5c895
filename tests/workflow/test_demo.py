"""The demo workflow end to end, in a temporary working directory."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]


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


CHAPTER2_TABLES = ["table_2_3_synthetic_als_test_area1", "f1_synthetic_als_test_area1",
                   "table_2_4_synthetic_als_test_area2", "f1_synthetic_als_test_area2",
                   "table_2_6_autzen_test", "table_2_8_autzen_test", "table_2_9",
                   "points_synthetic_als_test_area1", "points_synthetic_als_test_area2",
                   "points_autzen_test",
                   # the comparisons: height above ground (synthetic), per-cloud z-scores (Autzen)
                   "settings_synthetic_als_test_area2", "table_2_4_synthetic_als_test_area2_above_ground",
                   "settings_autzen_test", "table_2_6_autzen_test_per_cloud"]
CHAPTER2_FIGURES = ["figure_2_6_synthetic_als_test_area1", "figure_2_7_2_8_synthetic_als_test_area2",
                    "figure_2_10_2_11_autzen_test", "figure_2_12_synthetic_als_test_area1",
                    "figure_2_13_synthetic_als_test_area2", "figure_2_15_autzen_test",
                    "figure_2_16_synthetic_als", "figure_2_16_autzen"]


@pytest.mark.slow
def test_demo_regenerates_chapter2_tables_and_figures(demo_run):
    report = demo_run / "results" / "report" / "chapter2"
    for stem in CHAPTER2_TABLES:
        for ext in ("csv", "md", "tex"):
            assert (report / f"{stem}.{ext}").stat().st_size > 0, f"{stem}.{ext}"
    for stem in CHAPTER2_FIGURES:
        for ext in ("png", "svg"):
            assert (report / f"{stem}.{ext}").stat().st_size > 0, f"{stem}.{ext}"
    with open(report / "table_2_6_autzen_test.csv") as fh:
        rows = {r["support"]: r for r in csv.DictReader(fh)}
    # Autzen's run in Oakland3D's layout: the thesis's value beside ours (Table 2.6, R1.5, RF)
    assert rows["R1.5"]["RF thesis"] == "96.68"
    assert set(rows) >= {"R1", "R1.5", "R2", "R3"}
    run = [float(rows[s]["RF run"]) for s in ("R1", "R1.5", "R2", "R3")]
    assert max(run) > 80.0, run     # measured: 89-92 % (closing note of issue 4)
    with open(report / "settings_synthetic_als_test_area2.csv") as fh:
        oa = {(r["setting"], r["classifier"]): float(r["R1"]) for r in csv.DictReader(fh)}
    # test_area2's ground lies above all training ground: absolute z misleads the forest, the
    # height above the fitted ground does not (measured: RF 80 % -> 99.8 % at R1)
    assert oa[("height above ground", "RF")] >= 95.0, oa
    assert oa[("height above ground", "RF")] > oa[("default", "RF")], oa


@pytest.mark.slow
def test_demo_report_holds_the_chapter2_tables(demo_run):
    result = _run(["--report", "report.html"], demo_run)
    assert result.returncode == 0, result.stderr[-3000:]
    html = (demo_run / "report.html").read_text(errors="replace")
    assert "Table 2.6 layout (demo variant)" in html


@pytest.mark.slow
def test_demo_trains_and_scores_the_three_range_networks(demo_run):
    """Chapter 3 at demo size: each network beats the majority class on the test frames'
    points, and Tables 3.1-3.7 and Figures 3.6-3.7 are written (SemanticPOSS's layout)."""
    import json

    results = demo_run / "results" / "range"
    for network in ("unet", "segnet", "segunet3d"):
        model = results / "models" / "synthetic_frames" / "w512-m50-features" / f"{network}.safetensors"
        assert model.stat().st_size > 0 and model.with_suffix(".json").is_file()
        doc = json.loads((results / "metrics" / "synthetic_frames" / "test" / "w512-m50-features"
                          / f"{network}.json").read_text())
        support = [doc["per_class"][c]["support"] for c in doc["class_names"]]
        majority = max(support) / sum(support)
        assert doc["overall_accuracy"] > majority + 0.1, (network, doc["overall_accuracy"], majority)
        assert doc["run"]["stage"] == "range" and doc["without_postprocess"]["mean_iou"] is not None
    report = demo_run / "results" / "report" / "chapter3" / "synthetic_frames"
    for stem in ("table_3_1", "table_3_3", "table_3_5", "table_3_7"):
        assert (report / f"{stem}.csv").stat().st_size > 0, stem
    for stem in ("figure_3_6_frame0", "figure_3_7_frame0", "training_history"):
        assert (report / f"{stem}.png").stat().st_size > 0, stem
    with open(report / "table_3_1.csv") as fh:
        rows = {r["resolution"]: r for r in csv.DictReader(fh)}
    assert rows["64x1024"]["SegUNet3D thesis"] == "44.70" and rows["64x512"]["SegUNet3D run"]
