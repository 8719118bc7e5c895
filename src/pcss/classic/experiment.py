"""One Chapter 2 experiment cell: train a classifier on one scale, predict the test area, score.

The workflow's train / evaluate scripts call these, so they stay thin adapters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from pcss.classic.classifiers import build_classifier, canonical_name, fit_model, predict
from pcss.classic.data import IGNORE, PointSet, point_set, sample
from pcss.classic.model_io import split_column

THESIS_TRAIN_SAMPLE = 970_000   # Dublin: "970,000 points were selected randomly" (section 2.4.1)


def training_set(features: Iterable, tiles: Iterable, scale: Any, size: int | None = THESIS_TRAIN_SAMPLE,
                 seed: int = 0, feature_names: Sequence[str] | None = None,
                 ignore: int = IGNORE) -> PointSet:
    """The labelled, defined core points of one scale, then a seeded sample of ``size``
    (without replacement; all points if fewer, or if ``size`` is None)."""
    return sample(point_set(features, tiles, scale, feature_names, ignore=ignore), size, seed)


@dataclass
class CellResult:
    """A fitted model, its test predictions, and the metrics document."""

    model: Any
    prediction: np.ndarray
    metrics: dict[str, Any]


def train_and_evaluate(train: PointSet, test: PointSet, classifier: str, class_names: Sequence[str],
                       params: Mapping[str, Any] | None = None, *, threads: int = 1, seed: int = 0,
                       run: Mapping[str, Any] | None = None,
                       config: Mapping[str, Any] | None = None) -> CellResult:
    """Fit ``classifier`` on ``train``, predict ``test``, and build the metrics document
    (train / test seconds, the points dropped from the test area, the run's identity)."""
    from pcss.metrics import confusion_matrix, metrics_dict

    if train.columns != test.columns:
        raise ValueError(f"train and test columns differ: {train.columns} vs {test.columns}")
    model = build_classifier(classifier, params, threads=threads, seed=seed)
    train_s = fit_model(model, train.X, train.y, threads=threads)
    pred, test_s = predict(model, test.X, threads=threads)
    cm = confusion_matrix(test.y, pred, len(class_names))
    scales = [s for _, s in map(split_column, train.columns) if s]
    identity = {"classifier": canonical_name(classifier), "scale": scales[0] if scales else None,
                "train_points": len(train), "test_points": len(test), **dict(run or {})}
    doc = metrics_dict(cm, class_names, train_seconds=train_s, test_seconds=test_s,
                       dropped={**test.dropped, **{f"train_{k}": v for k, v in train.dropped.items()}},
                       config={"classifier": canonical_name(classifier), "params": dict(params or {}),
                               "threads": threads, "seed": seed, "feature_columns": train.columns,
                               **dict(config or {})},
                       run=identity)
    return CellResult(model, pred, doc)
