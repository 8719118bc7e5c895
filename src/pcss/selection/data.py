"""From a feature table and per-point classes to the matrix every scorer reads, and its result type.

All scorers share one preparation so that they score exactly the same points: rows where any
scored feature is NaN or infinite (too few neighbours) and rows of the ignore class are left
out, and both are counted and reported with the scores instead of being dropped silently.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import pyarrow as pa

from pcss.errors import CloudFormatError
from pcss.results.ranking import ranked

log = logging.getLogger(__name__)

FeatureInput = pa.Table | Mapping[str, Any]

# More classes than any point-cloud benchmark has (LAS holds 256 classification codes): a label of
# more distinct values is a measurement or an id, not a class, and ReliefF's searches (a pair of
# classes each) and the forest's nodes (a count per class each) grow with the classes' number.
MAX_CLASSES = 256


@dataclass(frozen=True)
class Prepared:
    """Finite feature matrix (float64, rows = kept points) with class codes 0..C-1."""

    X: np.ndarray
    y: np.ndarray
    names: tuple[str, ...]
    class_ids: np.ndarray  # original class id of each code
    undefined: int         # rows left out: some feature NaN/inf
    ignored: int           # rows left out: ignore class

    @property
    def n_classes(self) -> int:
        return len(self.class_ids)

    def priors(self) -> np.ndarray:
        return np.bincount(self.y, minlength=self.n_classes) / len(self.y)


@dataclass(frozen=True)
class Scores:
    """One score per feature from one scorer, with what was scored and how."""

    method: str
    scores: dict[str, float]
    points: int
    undefined: int
    ignored: int
    params: dict[str, Any] = field(default_factory=dict)

    def ranked(self) -> list[tuple[str, float]]:
        """Features by descending score; ties by name so the order never depends on dict order."""
        return ranked(self.scores)

    def summary(self) -> dict[str, Any]:
        return {"method": self.method, "points": self.points, "undefined": self.undefined,
                "ignored": self.ignored, "params": self.params}


def feature_columns(features: FeatureInput, exclude: Sequence[str] = ()) -> list[str]:
    """Every column of the table except `exclude`, in table order."""
    names = features.column_names if isinstance(features, pa.Table) else list(features)
    return [n for n in names if n not in set(exclude)]


def _column(features: FeatureInput, name: str, source: Any) -> np.ndarray:
    if isinstance(features, pa.Table):
        if name not in features.column_names:
            raise CloudFormatError(source, f"feature column {name!r} not in the table "
                                           f"(columns: {features.column_names})")
        return features.column(name).to_numpy(zero_copy_only=False)
    if name not in features:
        raise CloudFormatError(source, f"feature column {name!r} not given (have: {sorted(features)})")
    return np.asarray(features[name])


def prepare(features: FeatureInput, classes: Any, columns: Sequence[str] | None = None,
            ignore_class: int | None = None, source: Any = None) -> Prepared:
    """Stack the chosen feature columns, drop undefined and ignored rows, encode the classes."""
    names = tuple(columns) if columns is not None else tuple(feature_columns(features))
    if not names:
        raise CloudFormatError(source, "no feature columns to score")
    y_raw = np.asarray(classes)
    if y_raw.ndim != 1:
        raise CloudFormatError(source, f"classes must be one-dimensional, got shape {y_raw.shape}")
    X = np.empty((len(y_raw), len(names)), dtype=np.float64)
    for j, name in enumerate(names):
        col = _column(features, name, source)
        if len(col) != len(y_raw):
            raise CloudFormatError(source, f"feature {name!r} has {len(col)} rows, classes have {len(y_raw)}")
        if col.dtype.kind not in "biuf":
            raise CloudFormatError(source, f"feature column {name!r} is not numeric ({col.dtype})")
        X[:, j] = col
    ignored_mask = (y_raw == ignore_class) if ignore_class is not None else np.zeros(len(y_raw), bool)
    undefined_mask = ~np.isfinite(X).all(axis=1) & ~ignored_mask
    keep = ~(ignored_mask | undefined_mask)
    class_ids, y = np.unique(y_raw[keep], return_inverse=True)
    if len(class_ids) < 2:
        empty = [n for j, n in enumerate(names) if not np.isfinite(X[~ignored_mask, j]).any()]
        why = f"; column(s) {empty} are undefined (NaN or infinite) at every point" if empty else ""
        raise CloudFormatError(source, f"scoring needs at least two classes among the {int(keep.sum())} "
                                       f"usable points, found {class_ids.tolist()}{why}")
    if len(class_ids) > MAX_CLASSES:
        raise CloudFormatError(source, f"the label has {len(class_ids)} distinct values among the {int(keep.sum())} "
                                       f"usable points; scoring takes at most {MAX_CLASSES} classes "
                                       "(is it a class column?)")
    prepared = Prepared(X[keep], y.astype(np.int64), names, class_ids,
                        int(undefined_mask.sum()), int(ignored_mask.sum()))
    log.info("scoring %d points (%d undefined, %d ignored left out), %d features, %d classes",
             len(prepared.y), prepared.undefined, prepared.ignored, len(names), prepared.n_classes)
    return prepared


def make_scores(method: str, data: Prepared, values: np.ndarray, **params: Any) -> Scores:
    return Scores(method, {n: float(v) for n, v in zip(data.names, values)}, len(data.y),
                  data.undefined, data.ignored, params)
