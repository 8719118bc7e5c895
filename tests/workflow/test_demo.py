"""The demo workflow end to end, the way a user gets it and the way the team runs it.

One run in two steps (the demo's synthetic part is never computed twice): a copy of the clone with
nothing beside it and no PCSS_* variable runs the whole demo (its synthetic part: the samples are
absent), then the same copy with PCSS_SHARED_DATA runs what the real samples add."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]




def _run(args, workdir, env=None, snakefile=None):
    """Snakemake in workdir: its own Snakefile when workdir is a copy of the clone, else the checkout's."""
    env = env or {**os.environ, "PYTHONUNBUFFERED": "1"}
    snakefile = snakefile or (workdir / "Snakefile" if (workdir / "Snakefile").is_file() else REPO_ROOT / "Snakefile")
    cmd = [sys.executable, "-m", "snakemake", "-s", str(snakefile), "--cores", "2"]
    return subprocess.run(cmd + ["--directory", str(workdir)] + args, env=env,
                          capture_output=True, text=True, timeout=1500)


@pytest.fixture(scope="module")
def demo_alone(tmp_path_factory, clone_alone, env_alone):
    """The README's demo command in a copy of the clone alone: the synthetic part to the end."""
    copy = clone_alone(tmp_path_factory.mktemp("demo"))
    result = _run([], copy, env_alone)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    absent = [ln for ln in result.stderr.splitlines() if ln.startswith("pcss: sample ") and " is absent " in ln]
    assert len(absent) == 4, absent
    return copy


@pytest.fixture(scope="module")
def demo_run(demo_alone, shared_data, env_alone):
    """The same copy, the real samples added (only their jobs and those that read them run)."""
    env = {**env_alone, "PCSS_SHARED_DATA": str(shared_data)}
    result = _run([], demo_alone, env)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    reran = {line.split()[1] for line in result.stdout.splitlines() if line.startswith("rule ")}
    assert not reran & {"synthetic_scene", "train_range", "synthetic_frames"}, reran   # nothing synthetic again
    return demo_alone


@pytest.mark.slow
def test_the_demo_alone_writes_its_synthetic_results(demo_alone):
    tables = list((demo_alone / "results" / "report" / "chapter2").glob("*.csv"))
    assert tables, "no Chapter 2 table from the synthetic part"
    assert (demo_alone / "results" / "report" / "chapter3" / "synthetic_frames" / "index.md").is_file()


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
    # measured: 89-92 % (closing note of issue 4); benchmarks/threshold_spread.py autzen_rf (the
    # same split, RF of 30 trees): best support 91.68 +- 0.12 % over seeds and threads, the
    # majority class 50 %
    assert max(run) > 80.0, run
    with open(report / "settings_synthetic_als_test_area2.csv") as fh:
        oa = {(r["setting"], r["classifier"]): float(r["R1"]) for r in csv.DictReader(fh)}
    # test_area2's ground lies above all training ground: absolute z misleads the forest, the
    # height above the fitted ground does not (measured here: RF 80 % -> 99.8 % at R1). Measured
    # on the smaller scene of benchmarks/threshold_spread.py height_above_ground (6 scenes x 3
    # seeds x 1 / 2 threads): RF on height above ground 99.4 +- 0.4 % (majority class 55-58 %),
    # the floor 12 sd below. RF on absolute z scores 75-98 % by seed there, so "above ground beats
    # default" held for every seed by 0.7-24 points but only 0.6 sd on average: not asserted.
    assert oa[("height above ground", "RF")] >= 95.0, oa


@pytest.mark.slow
def test_demo_report_holds_the_chapter2_tables(demo_run):
    result = _run(["--report", "report.html"], demo_run)
    assert result.returncode == 0, result.stderr[-3000:]
    html = (demo_run / "report.html").read_text(errors="replace")
    assert "Table 2.6 layout (demo variant)" in html


@pytest.mark.slow
def test_demo_trains_and_scores_the_six_range_networks(demo_run):
    """Chapter 3 at demo size: each of the six networks, with its own loss, beats the majority
    class on the test frames' points, and Tables 3.1-3.7 and Figures 3.6-3.7 are written
    (SemanticPOSS's layout) with a run value in every network's column."""
    import json

    # OA minus the majority share (0.33 of the test frames' points; the majority-class model
    # scores 0), benchmarks/threshold_spread.py demo_deep on config.yaml as shipped: training
    # seeds 42, 1000, 1001, 1002 at 1 thread and 1000 at 2 (the demo pins 1 thread per job):
    # unet 0.520 +- 0.067 (floor 0.1 at 6.3 sd), segnet 0.356 +- 0.052 (4.9 sd), segunet3d
    # 0.543 +- 0.020 (22 sd), squeezesegv2 0.265 +- 0.033 (5.1 sd), pointseg 0.284 +- 0.046
    # (4.0 sd). SalsaNext is far from trained after 160 steps and lands in two modes, 0.135-0.187
    # or 0.432-0.456 (0.270 +- 0.160): no floor sits 4 sd away, so it is held to what does not
    # depend on the trajectory: its training loss falls (last epoch / first 0.50, 0.59, 0.60 over
    # three trainings: the bound 0.8 is 4.1 sd away; an untrained network's is 1) and it beats
    # the majority-class model on the same points (the lowest of the five +0.135).
    results = demo_run / "results" / "range"
    for network in ("unet", "segnet", "segunet3d", "squeezesegv2", "pointseg", "salsanext"):
        model = results / "models" / "synthetic_frames" / "w512-m50-features" / f"{network}.safetensors"
        assert model.stat().st_size > 0 and model.with_suffix(".json").is_file()
        doc = json.loads((results / "metrics" / "synthetic_frames" / "test" / "w512-m50-features"
                          / f"{network}.json").read_text())
        support = [doc["per_class"][c]["support"] for c in doc["class_names"]]
        majority = max(support) / sum(support)
        if network == "salsanext":   # far from trained in 160 steps: what it learned, not how far (below)
            losses = [e["train_loss"] for e in json.loads(model.with_name("salsanext.history.json").read_text())["epochs"]]
            assert losses[-1] < 0.8 * losses[0], losses
            assert doc["overall_accuracy"] > majority, (network, doc["overall_accuracy"], majority)
        else:
            assert doc["overall_accuracy"] > majority + 0.1, (network, doc["overall_accuracy"], majority)
        assert doc["run"]["stage"] == "range" and doc["without_postprocess"]["mean_iou"] is not None
    report = demo_run / "results" / "report" / "chapter3" / "synthetic_frames"
    for stem in ("table_3_1", "table_3_3", "table_3_5", "table_3_7"):
        assert (report / f"{stem}.csv").stat().st_size > 0, stem
    for stem in ("figure_3_6_frame0", "figure_3_7_frame0", "training_history"):
        assert (report / f"{stem}.png").stat().st_size > 0, stem
    with open(report / "table_3_1.csv") as fh:
        rows = {r["resolution"]: r for r in csv.DictReader(fh)}
    assert rows["64x1024"]["SegUNet3D thesis"] == "44.70"
    for label in ("U-Net", "SegNet", "SqueezeSegV2", "PointSeg", "SalsaNext", "SegUNet3D"):
        assert rows["64x512"][f"{label} run"], label


@pytest.mark.slow
def test_demo_trains_randlanet_per_subset_and_writes_chapter4(demo_run):
    """Chapter 4's second half at demo size: RandLA-Net on three of the street's subsets, each
    beating the majority class on every test point; Table 4.1 in Toronto-3D's layout with the run
    beside the published values, Table 4.2 (SPG) published only, Figure 4.5."""
    import json

    # OA minus the majority share (0.39), the same five runs as the range networks': D1 0.442 +-
    # 0.030 (floor 0.1 at 11 sd), D3 0.537 +- 0.008 (52 sd), D9 0.558 +- 0.036 (13 sd).
    results = demo_run / "results" / "points"
    for subset in ("D1", "D3", "D9"):
        model = results / "models" / "synthetic_mls" / subset / "randlanet.safetensors"
        assert model.stat().st_size > 0 and model.with_suffix(".json").is_file()
        doc = json.loads((results / "metrics" / "synthetic_mls" / "test" / subset / "randlanet.json").read_text())
        support = [doc["per_class"][c]["support"] for c in doc["class_names"]]
        majority = max(support) / sum(support)
        assert doc["overall_accuracy"] > majority + 0.1, (subset, doc["overall_accuracy"], majority)
        assert doc["run"]["stage"] == "points" and doc["points"] == sum(support)
    report = demo_run / "results" / "report" / "chapter4" / "synthetic_mls"
    for stem in ("table_4_1", "table_4_2", "figure_4_5", "figure_4_6"):
        assert any(report.glob(f"{stem}.*")), stem
    assert (report / "index.md").is_file()


@pytest.mark.slow
def test_demo_trains_superpoint_graph_per_subset_on_one_partition(demo_run):
    """Superpoint Graph at demo size: each split partitioned once for the three subsets, each
    model beating the majority class on every test point; Table 4.2 holds the run's rows."""
    import json

    import numpy as np

    results = demo_run / "results"
    graph = np.load(results / "superpoints" / "synthetic_mls" / "test" / "graph.npz", allow_pickle=False)
    assert len(graph["size"]) > 10 and graph["size"].sum() == len(graph["superpoint"])
    # OA minus the majority share (0.39; the majority-class model scores 0), benchmarks/
    # threshold_spread.py demo_spg (training seeds 1000, 1001 x 1 / 2 threads, 100 epochs, the
    # partition with retries in pieces): D1 0.407 +- 0.028 (floor 0.1 at 10.8 sd), D3 0.544 +-
    # 0.008 (57 sd), D9 0.509 +- 0.040 (10.2 sd). Under the earlier partition D3 was bimodal
    # (lowest run +0.165), still above this floor.
    for subset in ("D1", "D3", "D9"):
        doc = json.loads((results / "points" / "metrics" / "synthetic_mls" / "test" / subset / "spg.json").read_text())
        support = [doc["per_class"][c]["support"] for c in doc["class_names"]]
        majority = max(support) / sum(support)
        assert doc["overall_accuracy"] > majority + 0.1, (subset, doc["overall_accuracy"], majority)
        assert doc["run"]["method"] == "spg" and doc["points"] == sum(support)
        assert doc["test_pass"]["superpoints"] == len(graph["size"])
        assert doc["overall_accuracy"] <= doc["test_pass"]["oracle_oa"] + 1e-9     # no better than its partition
    table = (results / "report" / "chapter4" / "synthetic_mls" / "table_4_2.csv").read_text()
    assert "D_9" in table or "D9" in table
