"""Per-point evaluation: a confusion matrix and every score the thesis reports, as JSON.

Used by the classic classifiers (Chapter 2) and the deep models (Chapters 3, 4) alike: it sees
only class ids, never a model.

Conventions
-----------
- Confusion matrix ``cm[t, p]``: rows are the truth, columns the prediction, ids 0..C-1.
  Points whose truth is the ignore id are left out before counting (they are neither right
  nor wrong); a prediction outside 0..C-1 for a counted point is an error, not a silent miss.
- Each score is its own formula, with NaN exactly where its denominator is 0 (0 / 0):

  ============  ===========================  NaN when the class ...
  precision     TP / (TP + FP)               is never predicted
  recall        TP / (TP + FN)               is absent from the truth
  F1            2 TP / (2 TP + FP + FN)      is absent from both
  IoU           TP / (TP + FP + FN)          is absent from both
  ============  ===========================

  F1 is written in counts, so a class that is in the truth but never predicted has F1 = 0
  (and IoU = 0), as it should: precision is undefined there, the class was still missed.
  This equals 2PR / (P + R) wherever P and R are both defined and P + R > 0.
- Means (mIoU, mean accuracy = mean recall, mean precision, mean F1) are taken over the
  classes where the score is defined (NaN excluded), the usual semantic-segmentation rule:
  a class absent from both truth and predictions does not drag mIoU down, a class missed
  entirely counts as 0. scikit-learn's ``zero_division=0`` would instead count undefined
  precision as 0; the thesis (eqs. 2.14-2.16) does not meet the case.
- OA = trace / total (NaN on an empty matrix). Scores are fractions in [0, 1]; reports
  multiply by 100 for the thesis's percentages.
- JSON has no NaN: it is written as ``null``.
- ``run`` holds the neutral run keys (``pcss.results.run``); format version 2 introduced them
  (version 1 had Chapter 2's ``classifier`` / ``scale`` / ``test_area``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from pcss.io.atomic import json_safe, write_json
from pcss.results.run import run_of

FORMAT = "pcss-metrics"
FORMAT_VERSION = 2


def confusion_matrix(y_true, y_pred, n_classes: int, ignore: int | None = -1) -> np.ndarray:
    """int64 (C, C) counts, rows = truth, columns = prediction; truth == ignore left out."""
    t = np.asarray(y_true).ravel()
    p = np.asarray(y_pred).ravel()
    if t.shape != p.shape:
        raise ValueError(f"truth and prediction differ in length: {t.size} vs {p.size}")
    if ignore is not None:
        keep = t != ignore
        t, p = t[keep], p[keep]
    _check_ids(t, n_classes, "truth")
    _check_ids(p, n_classes, "prediction")
    flat = t.astype(np.int64) * n_classes + p.astype(np.int64)
    return np.bincount(flat, minlength=n_classes * n_classes).reshape(n_classes, n_classes)


def _check_ids(ids: np.ndarray, n_classes: int, what: str) -> None:
    if ids.size and (ids.min() < 0 or ids.max() >= n_classes):
        bad = np.unique(ids[(ids < 0) | (ids >= n_classes)])[:10]
        raise ValueError(f"{what} holds class id(s) {bad.tolist()} outside 0..{n_classes - 1} "
                         "(and not the ignore id)")


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    num = np.asarray(num, np.float64)
    den = np.asarray(den, np.float64)
    out = np.full(num.shape, np.nan)
    np.divide(num, den, out=out, where=den > 0)
    return out


def _nanmean(values: np.ndarray) -> float:
    finite = values[~np.isnan(values)]
    return float(finite.mean()) if finite.size else math.nan


def scores(cm) -> dict[str, Any]:
    """OA, per-class precision / recall / F1 / IoU (arrays), their means, supports."""
    cm = np.asarray(cm, np.int64)
    if cm.ndim != 2 or cm.shape[0] != cm.shape[1]:
        raise ValueError(f"a confusion matrix must be square, got shape {cm.shape}")
    tp = np.diag(cm).astype(np.float64)
    truth = cm.sum(axis=1)
    predicted = cm.sum(axis=0)
    fp, fn = predicted - tp, truth - tp
    precision, recall = _ratio(tp, predicted), _ratio(tp, truth)
    f1, iou = _ratio(2 * tp, 2 * tp + fp + fn), _ratio(tp, tp + fp + fn)
    total = cm.sum()
    return {
        "points": int(total),
        "overall_accuracy": float(tp.sum() / total) if total else math.nan,
        "precision": precision, "recall": recall, "f1": f1, "iou": iou,
        "support": truth, "predicted": predicted,
        "mean_iou": _nanmean(iou), "mean_accuracy": _nanmean(recall),
        "mean_precision": _nanmean(precision), "mean_f1": _nanmean(f1),
        "absent_from_predictions": np.flatnonzero((predicted == 0) & (truth > 0)),
        "absent_from_truth": np.flatnonzero(truth == 0),
    }


def metrics_dict(cm, class_names: Sequence[str], *, train_seconds: float | None = None,
                 test_seconds: float | None = None, dropped: Mapping[str, int] | None = None,
                 config: Mapping[str, Any] | None = None, run: Mapping[str, Any] | None = None,
                 extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The metrics document (DESIGN.md "Formats"), JSON-ready (NaN as None).

    ``run`` identifies the experiment for reports (``pcss.results.run.run_keys``); ``dropped`` the points left out before evaluation, by reason;
    ``config`` the configuration that produced it; ``extra`` any further top-level keys.
    """
    import pcss

    cm = np.asarray(cm, np.int64)
    names = [str(n) for n in class_names]
    if len(names) != cm.shape[0]:
        raise ValueError(f"{len(names)} class names for a {cm.shape[0]}-class confusion matrix")
    s = scores(cm)
    per_class = {name: {"precision": s["precision"][i], "recall": s["recall"][i],
                        "f1": s["f1"][i], "iou": s["iou"][i],
                        "support": s["support"][i], "predicted": s["predicted"][i]}
                 for i, name in enumerate(names)}
    doc = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "pcss_version": pcss.__version__,
        "run": dict(run or {}),
        "class_names": names,
        "confusion_matrix": cm,
        "confusion_matrix_axes": "rows = truth, columns = prediction",
        "points": s["points"],
        "overall_accuracy": s["overall_accuracy"],
        "mean_iou": s["mean_iou"], "mean_accuracy": s["mean_accuracy"],
        "mean_precision": s["mean_precision"], "mean_f1": s["mean_f1"],
        "per_class": per_class,
        "absent_from_predictions": [names[i] for i in s["absent_from_predictions"]],
        "absent_from_truth": [names[i] for i in s["absent_from_truth"]],
        "nan_policy": "0/0 is null; means exclude nulls",
        "train_seconds": train_seconds, "test_seconds": test_seconds,
        "dropped": dict(dropped or {}),
        "config": dict(config or {}),
        **dict(extra or {}),
    }
    return json_safe(doc)


def metrics_json(path: str | Path, cm, class_names: Sequence[str], **kwargs: Any) -> dict[str, Any]:
    """Write the metrics document to ``path`` atomically and return it (see ``metrics_dict``)."""
    doc = metrics_dict(cm, class_names, **kwargs)
    write_json(path, doc)
    return doc


def read_metrics(path: str | Path) -> dict[str, Any]:
    """Read a metrics document; ValueError naming the file if it is not one."""
    doc = json.loads(Path(path).read_text())
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"{path}: not a pcss metrics file (format {doc.get('format')!r})"
                         if isinstance(doc, dict) else f"{path}: not a pcss metrics file")
    if doc.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: metrics format version {doc.get('format_version')}, this pcss "
                         f"reads {FORMAT_VERSION} (rerun the job that wrote it)")
    run_of(doc, str(path))
    return doc
