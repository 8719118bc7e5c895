"""How the feature columns are normalised before a classifier sees them (thesis 2.4.10:
"Calculated values are normalized").

Three modes, one per experiment:

``train``             (as before) the pipeline's StandardScaler, fitted on the training sample,
                      is the only scaling: every cloud is scaled with the training part's
                      statistics. A feature whose scale shifts from one cloud to the next (point
                      density: volume density, omnivariance, sum of eigenvalues; terrain height:
                      z) then lands outside what the model saw.
``per_cloud_zscore``  each cloud's columns are first standardised with that cloud's own mean and
                      standard deviation;
``per_cloud_minmax``  each cloud's columns are first scaled to [0, 1] with that cloud's own
                      minimum and maximum.

A cloud is the whole split being trained or evaluated: every core point of every tile of it
(``CloudStats`` accumulates over tiles, so a tiled split gives the statistics of the untiled
cloud), or the whole file ``pcss predict`` labels. NaN values (undefined features) are left out
of the statistics and stay NaN. With a per-cloud mode a point's label depends on the cloud it
is labelled in (its extent, its mix of classes): the same file gives the same labels in the
workflow and in ``pcss predict``, a cut-out of it may not.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from pcss.errors import ConfigError

MODES = ("train", "per_cloud_zscore", "per_cloud_minmax")
DEFAULT = "train"


def check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ConfigError(f"normalisation must be one of {list(MODES)}, got {mode!r}")
    return mode


@dataclass
class CloudStats:
    """Per-column count, mean, standard deviation, minimum and maximum of a cloud's values,
    accumulated tile by tile (Chan's parallel update: no catastrophic cancellation)."""

    count: np.ndarray
    mean: np.ndarray
    m2: np.ndarray
    minimum: np.ndarray
    maximum: np.ndarray

    @classmethod
    def empty(cls, columns: int) -> "CloudStats":
        return cls(np.zeros(columns), np.zeros(columns), np.zeros(columns),
                   np.full(columns, np.inf), np.full(columns, -np.inf))

    @classmethod
    def of(cls, values: np.ndarray) -> "CloudStats":
        stats = cls.empty(values.shape[1])
        stats.add(values)
        return stats

    def add(self, values: np.ndarray) -> None:
        """Fold in a block of rows (NaN left out, per column)."""
        v = np.asarray(values, np.float64)
        finite = np.isfinite(v)
        n = finite.sum(axis=0).astype(np.float64)
        if not n.any():
            return
        filled = np.where(finite, v, 0.0)
        mean_b = np.divide(filled.sum(axis=0), n, out=np.zeros_like(n), where=n > 0)
        m2_b = (np.where(finite, v - mean_b, 0.0) ** 2).sum(axis=0)
        total = self.count + n
        delta = mean_b - self.mean
        self.mean = np.where(total > 0, self.mean + delta * np.divide(n, total, out=np.zeros_like(n),
                                                                      where=total > 0), 0.0)
        self.m2 = self.m2 + m2_b + delta ** 2 * np.divide(self.count * n, total, out=np.zeros_like(n),
                                                           where=total > 0)
        self.count = total
        self.minimum = np.minimum(self.minimum, np.where(finite, v, np.inf).min(axis=0))
        self.maximum = np.maximum(self.maximum, np.where(finite, v, -np.inf).max(axis=0))

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.divide(self.m2, self.count, out=np.zeros_like(self.m2), where=self.count > 0))

    def as_dict(self, columns) -> dict[str, Any]:
        return {c: {"count": int(n), "mean": float(m), "std": float(s), "min": float(lo), "max": float(hi)}
                for c, n, m, s, lo, hi in zip(columns, self.count, self.mean, self.std, self.minimum,
                                               self.maximum)}


def normalise(X: np.ndarray, mode: str, stats: CloudStats | None) -> np.ndarray:
    """``X`` scaled by ``mode`` with the cloud's ``stats`` (``train``: unchanged). A constant
    column (zero spread) becomes 0."""
    check_mode(mode)
    if mode == "train":
        return X
    if stats is None:
        raise ValueError(f"normalisation {mode} needs the cloud's statistics")
    if mode == "per_cloud_zscore":
        centre, spread = stats.mean, stats.std
    else:
        centre, spread = stats.minimum, stats.maximum - stats.minimum
    safe = np.where(np.isfinite(spread) & (spread > 0), spread, 1.0)
    out = (np.asarray(X, np.float64) - np.where(np.isfinite(centre), centre, 0.0)) / safe
    return np.where(np.isfinite(spread) & (spread > 0), out, np.where(np.isnan(X), np.nan, 0.0)).astype(np.float32)


def record(mode: str, stats: CloudStats | None, columns) -> Mapping[str, Any]:
    """What a model file keeps of its normalisation: the mode and the training cloud's stats."""
    return {"mode": mode, "train_stats": None if stats is None else stats.as_dict(columns)}
