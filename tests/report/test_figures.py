"""Chapter 2 figures render headless and are written atomically as PNG and SVG."""

from __future__ import annotations

import numpy as np
import pytest

from pcss.classic.jobs import classic_run
from pcss.report import figures as F
from pcss.results.metrics import metrics_dict

NAMES = ["building", "vegetation", "ground"]


@pytest.fixture(scope="module")
def metrics():
    rng = np.random.default_rng(0)
    out = []
    for scale in ("r0.5", "r1", "r3"):
        for clf in ("lda", "rf", "knn"):
            cm = rng.integers(0, 50, (3, 3)) + np.diag([400, 300, 500])
            out.append(metrics_dict(cm, NAMES, run=classic_run(clf, scale, "d", "a")))
    return out


def _is_png(path):
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_prf_figure(metrics, tmp_path):
    fig = F.prf_figure(metrics, "Precision, recall and F1: demo")
    axes = fig.get_axes()
    assert len(axes) == 9                                   # 3 classes x 3 scores
    assert axes[0].get_title() == "building: Precision"
    assert len(axes[0].patches) == 9                        # 3 classifiers x 3 supports
    first = metrics[0]["per_class"]["building"]["precision"]   # LDA at R0.5, leftmost bar
    assert axes[0].patches[0].get_height() == pytest.approx(100 * first)
    png, svg = F.write_figure(fig, tmp_path / "prf")
    assert _is_png(png) and svg.read_text().lstrip().startswith("<?xml")


def test_importance_figure(tmp_path):
    imps = [{"run": classic_run("rf", s, "d"), "columns": ["planarity_" + s, "verticality_" + s, "height"],
             "features": ["planarity", "verticality", "height"],
             "impurity": {"planarity_" + s: 0.2, "verticality_" + s: 0.5, "height": 0.3},
             "permutation": {"planarity_" + s: {"mean": 0.01, "std": 0.002},
                             "verticality_" + s: {"mean": 0.2, "std": 0.01},
                             "height": {"mean": 0.1, "std": 0.01}}} for s in ("r1", "r2")]
    fig = F.importance_figure(imps, title="RF importance")
    ax = fig.get_axes()[0]
    assert ax.get_title() == "R1"
    assert [t.get_text() for t in ax.get_yticklabels()] == ["planarity", "height", "verticality"]
    assert F.write_figure(F.importance_figure(imps, "permutation"), tmp_path / "perm", ("png",))
    with pytest.raises(ValueError, match="no permutation importances"):
        F.importance_figure([{"run": classic_run("rf", "r1", "d"), "columns": ["a"], "features": ["a"],
                              "impurity": {"a": 1.0}, "permutation": None}], "permutation")


def test_topdown_figure(metrics, tmp_path):
    rng = np.random.default_rng(1)
    xy = rng.random((5000, 2)) * [200, 100]
    truth = (xy[:, 0] // 70).astype(int)
    truth[:50] = -1
    best, worst = F.best_and_worst(metrics)
    assert best["overall_accuracy"] >= worst["overall_accuracy"]
    fig = F.topdown_figure(xy, truth, [(F.run_title(best), truth),
                                       (F.run_title(worst), rng.integers(0, 3, 5000))],
                           NAMES, max_points=2000, title="Ground truth, best, worst")
    axes = fig.get_axes()
    assert [a.get_title() for a in axes][0] == "ground truth" and len(axes) == 3
    assert "OA " in axes[1].get_title()
    assert len(axes[0].collections[0].get_offsets()) == 2000   # thinned, seeded
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["building", "vegetation", "ground", "ignored / not predicted"]
    png, svg = F.write_figure(fig, tmp_path / "topdown")
    assert _is_png(png) and svg.stat().st_size < 2_000_000   # points rasterised inside the SVG
    with pytest.raises(ValueError, match="labels for 5000 points"):
        F.topdown_figure(xy, truth, [("bad", truth[:10])], NAMES)


def test_class_colours_are_distinct():
    colours = F.class_colours(["building", "vegetation", "ground", "car", "pole", "vegetation2"])
    assert colours[:3] == ["#d62728", "#2ca02c", "#8c6d31"] and len(set(colours)) == 6
