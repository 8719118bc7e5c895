"""Build one Chapter 2 report item (``pcss.classic.config.ReportItem``) from the job outputs.

- ``item_table``: an OA table (Tables 2.3-2.6 layout), an F1 table (2.7 / 2.8 layout, or the
  best run's F1 alone), Table 2.9 (times) or the points evaluated / dropped per support, as
  ``(title, DataFrame)``;
- ``item_figure``: precision/recall/F1 (Figures 2.12-2.15), feature importance (2.16) or the
  top-down ground truth / best / worst rendering (2.6-2.11), as a matplotlib Figure.

Tables and figures themselves are ``pcss.report.tables`` / ``pcss.report.figures``; this module
only picks the inputs for each item.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import pandas as pd

from pcss.classic.config import ReportItem


def item_table(item: ReportItem, metrics: Sequence[Mapping[str, Any]],
               sections: Sequence[Mapping[str, Any]] | None = None,
               reference_dir=None) -> tuple[str, pd.DataFrame]:
    """``(title, DataFrame)`` of a table item from the metrics documents it reads."""
    from pcss.report import tables

    ref_dir = tables.REFERENCE_DIR if reference_dir is None else reference_dir
    if item.kind == "times":
        return item.title, tables.times_table(metrics, sections, tables.load_reference("2.9", ref_dir))
    group = tables.select(metrics, item.dataset, item.area)
    if not group:
        raise ValueError(f"{item.stem}: no metrics of {item.dataset} {item.area} among the inputs")
    if item.kind == "oa":
        if item.thesis:
            return item.title, tables.oa_table(group, item.thesis, tables.load_reference(item.thesis, ref_dir))
        empty = pd.DataFrame(index=pd.Index([], name="support", dtype=str))
        df = tables.oa_table(group, "2.3", empty)
        return item.title, df.xs("run", axis=1, level="value", drop_level=False)
    if item.kind == "points":
        return item.title, points_table(group)
    if item.kind == "f1":
        if item.thesis:
            return item.title, tables.f1_table(group, item.thesis, tables.load_reference(item.thesis, ref_dir))
        empty = pd.DataFrame(columns=["average_f1", "overall_accuracy"],
                             index=pd.Index([], name="method"), dtype=float)
        return item.title, tables.f1_table(group, "2.7", empty)
    raise ValueError(f"{item.stem}: {item.kind!r} is not a table")


def item_figure(item: ReportItem, *, metrics: Sequence[Mapping[str, Any]] = (),
                importances: Sequence[Mapping[str, Any]] = (), predictions: Sequence = (),
                tiles: Sequence = (), max_points: int = 400_000, seed: int = 0):
    """The figure of a figure item.

    ``prf``: ``metrics`` of its test area. ``importance``: the ``importances`` of its dataset,
    one per support. ``topdown``: the area's ``metrics`` and, in the same order, the paths of
    their ``predictions`` files, and the split's ``tiles`` (for coordinates and ground truth).
    """
    from pcss.report import figures

    if item.kind == "prf":
        return figures.prf_figure(metrics, title=item.title)
    if item.kind == "importance":
        from pcss.report.tables import _support_key, support_label

        ordered = sorted(importances, key=lambda imp: _support_key(support_label(imp["scale"])))
        return figures.importance_figure(ordered, kind=item.variant or "impurity", title=item.title)
    if item.kind == "topdown":
        from pcss.classic.jobs import core_points, read_predictions

        metrics = list(metrics)
        if len(metrics) != len(predictions):
            raise ValueError(f"{item.stem}: {len(metrics)} metrics but {len(predictions)} prediction files")
        best, worst = figures.best_and_worst(metrics)
        xy, truth = core_points(tiles)
        panels = []
        for label, doc in (("best", best), ("worst", worst)):
            pred, _ = read_predictions(predictions[metrics.index(doc)])
            if len(pred) != len(truth):
                raise ValueError(f"{item.stem}: {len(pred)} predictions for {len(truth)} core points")
            panels.append((f"{label}: {figures.run_title(doc)}", pred))
        return figures.topdown_figure(xy, truth, panels, best["class_names"],
                                      max_points=max_points, seed=seed, title=item.title)
    raise ValueError(f"{item.stem}: {item.kind!r} is not a figure")


def points_table(metrics: Sequence[Mapping[str, Any]]) -> pd.DataFrame:
    """Per support of one test area: labelled core points of the test area, how many were
    evaluated and how many dropped because their features are undefined there (count and %),
    and the same for the training split (before the sample) with the sample's size.

    The counts do not depend on the classifier; a disagreement between two classifiers' metrics
    of one support is an error (they would not have been scored on the same points).
    """
    from pcss.report.tables import _run, _support_key, support_label

    rows: dict[str, dict[str, float]] = {}
    for m in metrics:
        d = m.get("dropped") or {}
        test_undefined = int(d.get("undefined_features", 0))
        train_undefined = int(d.get("train_undefined_features", 0))
        evaluated = int(m.get("points") or 0)
        train_points = int((m.get("run") or {}).get("train_points") or 0)
        train_defined = train_points + int(d.get("train_not_sampled", 0))
        row = {
            "test labelled": evaluated + test_undefined, "test evaluated": evaluated,
            "test dropped (undefined)": test_undefined,
            "test dropped %": 100.0 * test_undefined / max(evaluated + test_undefined, 1),
            "train labelled": train_defined + train_undefined,
            "train dropped (undefined)": train_undefined,
            "train dropped %": 100.0 * train_undefined / max(train_defined + train_undefined, 1),
            "train sample": train_points,
        }
        label = support_label(_run(m)["scale"])
        if label in rows and rows[label] != row:
            raise ValueError(f"support {label}: classifiers were scored on different points "
                             f"({rows[label]} vs {row})")
        rows[label] = row
    df = pd.DataFrame.from_dict(rows, orient="index")
    df.index.name = "support"
    return df.loc[sorted(df.index, key=_support_key)].round(2)
