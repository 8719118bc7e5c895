"""Chapter 2's figures from metrics, importances and predictions.

- ``prf_figure``: precision, recall and F1 per class, per classifier and support (Figures
  2.12-2.15): one panel per (class, score), classifiers along x, one bar per support;
- ``importance_figure``: RF feature importance ranked, one panel per support (Figure 2.16);
- ``topdown_figure``: (a) ground truth beside the best and the worst prediction, seen from
  above, coloured by class with one legend (Figures 2.6-2.11), at page width as every
  point-cloud figure of the report (``clouds``).

Drawn with matplotlib's Agg canvas (no pyplot, no global backend), written atomically as PNG
and SVG (``save_figure`` from ``ranking_figures``), the PNG at the figure's own resolution.
Point renderings are rasterised inside the SVG, so an SVG of a million points stays small.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from pcss.report.clouds import canvas_figure, cloud_figure, lettered
from pcss.report.ranking_figures import save_figure
from pcss.report.tables import method_key, support_key
from pcss.results.run import run_of

SCORES = ("precision", "recall", "f1")
SCORE_TITLES = {"precision": "Precision", "recall": "Recall", "f1": "F1 score"}
CHART_DPI = 150     # the bar charts' resolution (the point-cloud figures': clouds.DPI)


def _figure(width: float, height: float, dpi: float = CHART_DPI):
    return canvas_figure(width, height, dpi)


# --------------------------------------------------------------------------- Figures 2.12-2.15

def _prf_values(metrics: Iterable[Mapping[str, Any]]):
    """{(class, score): {(method, support): value %}}, the classes, methods (id -> label),
    supports."""
    values: dict = {}
    classes, classifiers, supports = [], {}, []
    for m in metrics:
        run = run_of(m, "metrics document")
        clf, sup = run["method"], run["variant_label"]
        classifiers.setdefault(clf, run["method_label"])
        supports += [sup] if sup not in supports else []
        for cname, per in (m.get("per_class") or {}).items():
            classes += [cname] if cname not in classes else []
            for score in SCORES:
                v = per.get(score)
                values.setdefault((cname, score), {})[(clf, sup)] = np.nan if v is None else 100 * v
    classifiers = dict(sorted(classifiers.items(), key=lambda kv: method_key(kv[0])))
    supports.sort(key=support_key)
    return values, classes, classifiers, supports


def prf_figure(metrics: Iterable[Mapping[str, Any]], title: str = ""):
    """Precision / recall / F1 (%) of one test area: rows = classes, columns = scores."""
    values, classes, classifiers, supports = _prf_values(list(metrics))
    if not classes:
        raise ValueError("no per-class scores in the metrics given")
    fig = _figure(4.0 * len(SCORES), 2.4 * len(classes) + 0.6)
    axes = fig.subplots(len(classes), len(SCORES), squeeze=False, sharey=True)
    colours = _support_colours(len(supports))
    width = 0.8 / len(supports)
    x = np.arange(len(classifiers))
    for i, cname in enumerate(classes):
        for j, score in enumerate(SCORES):
            ax = axes[i, j]
            cell = values.get((cname, score), {})
            for k, sup in enumerate(supports):
                heights = [cell.get((c, sup), np.nan) for c in classifiers]
                ax.bar(x + (k - (len(supports) - 1) / 2) * width, heights, width,
                       color=colours[k], label=sup)
            ax.set_xticks(x, list(classifiers.values()), fontsize=8)
            ax.set_ylim(0, 100)
            ax.grid(axis="y", linewidth=0.4, alpha=0.5)
            ax.set_title(f"{cname.replace('_', ' ')}: {SCORE_TITLES[score]}", fontsize=9)
            if j == 0:
                ax.set_ylabel("%")
    axes[0, -1].legend(title="support", fontsize=7, title_fontsize=7, loc="lower right", ncols=2)
    if title:
        fig.suptitle(title)
    return fig


def _support_colours(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(v) for v in np.linspace(0.1, 0.9, max(n, 1))][:n]


# --------------------------------------------------------------------------- Figure 2.16

def importance_figure(importances: Sequence[Mapping[str, Any]], kind: str = "impurity",
                      title: str = ""):
    """One horizontal ranked bar chart per support, from importance documents
    (``pcss.results.importance``).

    ``kind``: ``impurity`` (mean decrease in impurity, as the thesis) or ``permutation``
    (mean accuracy drop, with its standard deviation as error bars).
    """
    importances = [imp for imp in importances if imp.get(kind)]
    if not importances:
        raise ValueError(f"no {kind} importances given")
    n_feat = max(len(imp[kind]) for imp in importances)
    fig = _figure(3.2 * len(importances), 0.28 * n_feat + 1.2)
    axes = fig.subplots(1, len(importances), squeeze=False)[0]
    for ax, imp in zip(axes, importances):
        values = {c: (v["mean"], v["std"]) if isinstance(v, Mapping) else (v, 0.0)
                  for c, v in imp[kind].items()}
        ranked = sorted(values, key=lambda c: values[c][0])   # smallest at the bottom
        bare = dict(zip(imp["columns"], imp["features"]))
        ax.barh(range(len(ranked)), [values[c][0] for c in ranked],
                xerr=[values[c][1] for c in ranked] if kind == "permutation" else None,
                color="#4e79a7")
        ax.set_yticks(range(len(ranked)), [bare[c].replace("_", " ") for c in ranked], fontsize=8)
        ax.set_title(_support_title(imp), fontsize=9)
        ax.set_xlabel("mean decrease in impurity" if kind == "impurity" else "accuracy drop",
                      fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def _support_title(imp: Mapping[str, Any]) -> str:
    return run_of(imp, "importance document")["variant_label"]


# --------------------------------------------------------------------------- Figures 2.6-2.11

def topdown_figure(xy, truth, predictions: Sequence[tuple[str, Any]], class_names: Sequence[str],
                   *, ignore: int = -1, max_points: int | None = 400_000, seed: int = 0,
                   title: str = "", area: str = "test area"):
    """Top-down view: (a) ground truth, then (b), (c)... each (title, predicted ids) panel, the
    same points (``clouds.cloud_figure``: the window, the grid, the markers).

    ``xy`` (n, 2+) in metres; ``truth`` and predictions (n,) class ids, ``ignore`` drawn light
    grey: a run that left points out (their features undefined at its support) passes the
    ignore id there, so that every panel shows the same points. Thinned to ``max_points``
    (seeded) so that large test areas render in seconds.
    """
    xy, truth = np.asarray(xy, np.float64)[:, :2], np.asarray(truth)
    panels = [("ground truth", truth)] + [(t, np.asarray(p)) for t, p in predictions]
    for name, ids in panels:
        if ids.shape != truth.shape or len(truth) != len(xy):
            raise ValueError(f"panel {name!r}: {len(ids)} labels for {len(xy)} points")
    titles = lettered([name for name, _ in panels])
    return cloud_figure([(t, xy, np.where(ids == ignore, -1, ids)) for t, (_, ids) in zip(titles, panels)],
                        class_names, max_points=max_points, seed=seed, title=title, area=area)


def best_and_worst(metrics: Iterable[Mapping[str, Any]]) -> tuple[Mapping, Mapping]:
    """The highest- and lowest-OA metrics documents of a test area (what Figures 2.6-2.11 show)."""
    scored = [m for m in metrics if m.get("overall_accuracy") is not None]
    if not scored:
        raise ValueError("no metrics with an overall accuracy")
    return (max(scored, key=lambda m: m["overall_accuracy"]),
            min(scored, key=lambda m: m["overall_accuracy"]))


def run_title(m: Mapping[str, Any]) -> str:
    """``RF, R3 (OA 93.12%)``: a panel title in the thesis's words."""
    run = run_of(m, "metrics document")
    return f"{run['method_label']}, {run['variant_label']} (OA {100 * m['overall_accuracy']:.2f}%)"


def write_figure(fig, path: str | Path, formats: Sequence[str] = ("png", "svg"),
                 dpi: float | None = None) -> list[Path]:
    """Write ``fig`` as path.<format> for each format, atomically, at its own resolution (a
    point-cloud figure's 300 dpi, a chart's 150) unless ``dpi`` says otherwise."""
    return save_figure(fig, path, formats, dpi or fig.dpi)
