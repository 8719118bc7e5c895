"""Chapter 2's figures from metrics, importances and predictions.

- ``prf_figure``: precision, recall and F1 per class, per classifier and support (Figures
  2.12-2.15): one panel per (class, score), classifiers along x, one bar per support;
- ``importance_figure``: RF feature importance ranked, one panel per support (Figure 2.16);
- ``topdown_figure``: ground truth beside the best and the worst prediction, seen from above,
  coloured by class with a legend (Figures 2.6-2.11).

Drawn with matplotlib's Agg canvas (no pyplot, no global backend), written atomically as PNG
and SVG (``save_figure`` from ``ranking_figures``). Point renderings are rasterised inside the
SVG, so an SVG of a million points stays small.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from pcss.report.ranking_figures import save_figure
from pcss.report.tables import method_key, support_key
from pcss.results.run import run_of

SCORES = ("precision", "recall", "f1")
SCORE_TITLES = {"precision": "Precision", "recall": "Recall", "f1": "F1 score"}
# Colours by class name where the name is known (thesis figures: red buildings, green
# vegetation, grey/brown ground); other classes take tab10 colours in order.
CLASS_COLOURS = {"building": "#d62728", "vegetation": "#2ca02c", "high_vegetation": "#2ca02c",
                 "ground": "#8c6d31", "low_vegetation": "#98df8a", "water": "#1f77b4",
                 "unclassified": "#7f7f7f"}
TAB10 = ("#1f77b4", "#ff7f0e", "#9467bd", "#17becf", "#bcbd22", "#e377c2", "#7f7f7f",
         "#8c564b", "#aec7e8", "#ffbb78")
IGNORED_COLOUR = "#d9d9d9"


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def class_colours(class_names: Sequence[str]) -> list[str]:
    """One colour per class: by name where known, otherwise tab10 in order (no repeats)."""
    out, spare = [], iter(c for c in TAB10 if c not in CLASS_COLOURS.values())
    for name in class_names:
        colour = CLASS_COLOURS.get(str(name).lower())
        out.append(colour if colour and colour not in out else next(spare, "#000000"))
    return out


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

def _thin(n: int, max_points: int | None, seed: int) -> np.ndarray:
    if max_points is None or n <= max_points:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, size=max_points, replace=False))


def topdown_figure(xy, truth, predictions: Sequence[tuple[str, Any]], class_names: Sequence[str],
                   *, ignore: int = -1, max_points: int | None = 400_000, seed: int = 0,
                   point_size: float | None = None, title: str = ""):
    """Top-down view: ground truth, then each (title, predicted ids) panel, same points.

    ``xy`` (n, 2+) in metres; ``truth`` and predictions (n,) class ids, ``ignore`` drawn light
    grey: a run that left points out (their features undefined at its support) passes the
    ignore id there, so that every panel shows the same points. Points are drawn in random order (no class systematically on top) and thinned to
    ``max_points`` (seeded) so that large test areas render in seconds.
    """
    xy = np.asarray(xy, np.float64)[:, :2]
    origin = xy.min(axis=0) if len(xy) else np.zeros(2)
    xy = xy - origin   # UTM-sized tick labels would crowd the axes: show metres from the corner
    truth = np.asarray(truth)
    panels = [("ground truth", truth)] + [(t, np.asarray(p)) for t, p in predictions]
    for name, ids in panels:
        if ids.shape != truth.shape or len(truth) != len(xy):
            raise ValueError(f"panel {name!r}: {len(ids)} labels for {len(xy)} points")
    rng = np.random.default_rng(seed)
    idx = _thin(len(xy), max_points, seed)
    idx = idx[rng.permutation(len(idx))]
    colours = np.array(class_colours(class_names) + [IGNORED_COLOUR])
    extent = np.ptp(xy[idx], axis=0) if len(idx) else np.ones(2)
    aspect = float(extent[1] / extent[0]) if extent[0] > 0 else 1.0
    width = 4.2
    fig = _figure(width * len(panels), min(max(width * aspect, 2.0), 12.0) + 0.9)
    axes = fig.subplots(1, len(panels), squeeze=False, sharex=True, sharey=True)[0]
    size = point_size if point_size is not None else float(np.clip(6e4 / max(len(idx), 1), 0.3, 6.0))
    for ax, (name, ids) in zip(axes, panels):
        cid = np.where((ids == ignore) | (ids < 0) | (ids >= len(class_names)), len(class_names), ids)
        ax.scatter(xy[idx, 0], xy[idx, 1], c=colours[cid[idx]], s=size, marker=".",
                   linewidths=0, rasterized=True)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel(f"x - {origin[0]:.0f}", fontsize=8)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel(f"y - {origin[1]:.0f}", fontsize=8)
    _class_legend(fig, axes, class_names, colours)
    if title:
        fig.suptitle(title)
    return fig


def _class_legend(fig, axes, class_names, colours) -> None:
    from matplotlib.patches import Patch

    handles = [Patch(color=colours[i], label=str(n).replace("_", " ")) for i, n in enumerate(class_names)]
    handles.append(Patch(color=IGNORED_COLOUR, label="ignored / not predicted"))
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=8,
               frameon=False)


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


def write_figure(fig, path: str | Path, formats: Sequence[str] = ("png", "svg"), dpi: int = 150) -> list[Path]:
    """Write ``fig`` as path.<format> for each format, atomically."""
    return save_figure(fig, path, formats, dpi)
