"""Discretisation of a numeric feature for the contingency-table scorers (IG, Chi²).

Three methods, all returning integer bin codes (a bin = an interval of the feature's values):

``mdl`` (default)
    Supervised, Fayyad & Irani (1993) minimum-description-length splitting: recursively cut
    the interval at the point of minimum class entropy and keep the cut only if its gain
    beats the MDL cost ``(log2(N-1) + delta) / N``. This is what WEKA's InfoGainAttributeEval
    and ChiSquaredAttributeEval use (weka.filters.supervised.attribute.Discretize), the tools
    the thesis names. Two deliberate differences from WEKA: the cost uses the paper's
    ``log2(N - 1)`` (WEKA counts distinct-value boundaries instead), and for speed the
    candidate cuts are limited to ``max_candidates`` quantiles of the feature (``None`` =
    every boundary between distinct values, as WEKA does). Because the MDL cost depends on N
    and not on the number of candidates, the limit only coarsens where cuts can go.
``equal_frequency``
    ``bins`` quantile bins, unsupervised.
``unique``
    One bin per distinct value (for features that are already discrete).

Equal values always share a bin, so a cut never separates identical points.
"""

from __future__ import annotations

import math
from typing import Iterator

import numpy as np

from pcss.selection.data import Prepared

METHODS = ("mdl", "equal_frequency", "unique")


def entropy_bits(counts: np.ndarray) -> np.ndarray:
    """Shannon entropy (bits) of class counts along the last axis; 0 for empty rows."""
    counts = np.asarray(counts, dtype=np.float64)
    total = counts.sum(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(total > 0, counts / total, 0.0)
        terms = np.where(p > 0, p * np.log2(p), 0.0)
    return -terms.sum(axis=-1)


def contingency(codes: np.ndarray, y: np.ndarray, n_classes: int) -> np.ndarray:
    """Counts of (bin, class) pairs: the A_ij of eq. 4.2; empty bins removed."""
    n_bins = int(codes.max()) + 1 if codes.size else 0
    table = np.bincount(codes * n_classes + y, minlength=n_bins * n_classes).reshape(n_bins, n_classes)
    return table[table.sum(axis=1) > 0]


def _codes_from_edges(x: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Bin codes for cut values `edges` (bin i holds edges[i-1] < x <= edges[i])."""
    return np.searchsorted(edges, x, side="left").astype(np.int64)


def _quantile_edges(sorted_x: np.ndarray, n: int) -> np.ndarray:
    """At most n-1 distinct interior quantiles (data values, so every bin is non-empty).

    Ties collapse and the maximum is never an edge, so equal values stay in one bin.
    """
    if n <= 1 or sorted_x.size == 0:
        return np.empty(0)
    # Inverted-CDF quantile: the smallest value with at least a fraction q of points at or below.
    ranks = np.ceil(np.arange(1, n) / n * sorted_x.size).astype(np.int64) - 1
    qs = sorted_x[ranks]
    return np.unique(qs[qs < sorted_x[-1]])


def candidate_bins(x: np.ndarray, max_candidates: int | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fine bins among which MDL chooses its cuts: (codes, lowest value, highest value) per bin.

    Every distinct value is its own bin when there are at most `max_candidates` of them (or no
    limit is set); otherwise the bins are `max_candidates` quantile bins.
    """
    xs = np.sort(x)
    distinct = xs[np.r_[True, xs[1:] != xs[:-1]]] if xs.size else xs
    if max_candidates is None or distinct.size <= max_candidates:
        return np.searchsorted(distinct, x).astype(np.int64), distinct, distinct
    edges = _quantile_edges(xs, max_candidates)
    codes = _codes_from_edges(x, edges)
    lowest = xs[np.searchsorted(xs, np.r_[-np.inf, edges], side="right")]
    return codes, lowest, np.append(edges, xs[-1])


def _mdl_accepts(whole: np.ndarray, left: np.ndarray, right: np.ndarray) -> bool:
    """Fayyad & Irani's stopping rule for one cut of an interval with class counts `whole`."""
    n = whole.sum()
    if n < 2:
        return False
    h, h1, h2 = (float(entropy_bits(c)) for c in (whole, left, right))
    n1 = left.sum()
    gain = h - (n1 * h1 + (n - n1) * h2) / n
    k, k1, k2 = (int(np.count_nonzero(c)) for c in (whole, left, right))
    delta = _log2_3k_minus_2(k) - (k * h - k1 * h1 - k2 * h2)
    return gain > (math.log2(n - 1) + delta) / n


def _log2_3k_minus_2(k: int) -> float:
    """log2(3^k - 2) for k classes in an interval. 3.0 ** k overflows from k = 647 on (a label
    column of many distinct values); long before, the -2 is below a float's precision, so
    there it is k log2(3)."""
    return math.log2(3.0 ** k - 2.0) if k < 600 else k * math.log2(3.0)


def _best_cut(table: np.ndarray) -> int | None:
    """Index j (1..B-1) splitting bins [:j] | [j:] with least weighted class entropy."""
    if len(table) < 2:
        return None
    left = np.cumsum(table, axis=0)[:-1]
    right = table.sum(axis=0) - left
    n_left, n_right = left.sum(axis=1), right.sum(axis=1)
    weighted = n_left * entropy_bits(left) + n_right * entropy_bits(right)
    # First minimum: deterministic, and the lower cut when several are equally good.
    return int(np.argmin(weighted)) + 1


def mdl_cut_bins(table: np.ndarray) -> list[int]:
    """Accepted cut positions (bin indices) over fine bins with class counts `table`, sorted.

    Iterative rather than recursive: a large, informative feature can accept hundreds of cuts.
    """
    cuts: list[int] = []
    stack = [(0, len(table))]
    while stack:
        lo, hi = stack.pop()
        sub = table[lo:hi]
        j = _best_cut(sub)
        if j is None or not _mdl_accepts(sub.sum(axis=0), sub[:j].sum(axis=0), sub[j:].sum(axis=0)):
            continue
        cuts.append(lo + j)
        stack.extend([(lo, lo + j), (lo + j, hi)])
    return sorted(cuts)


def mdl_codes(x: np.ndarray, y: np.ndarray, n_classes: int,
              max_candidates: int | None = 1024) -> tuple[np.ndarray, np.ndarray]:
    """MDL bin codes of x and the cut values (midpoints between neighbouring bins, as WEKA)."""
    fine, lowest, highest = candidate_bins(x, max_candidates)
    n_fine = len(highest)
    table = np.bincount(fine * n_classes + y, minlength=n_fine * n_classes).reshape(n_fine, n_classes)
    cuts = np.asarray(mdl_cut_bins(table), dtype=np.int64)
    cut_values = (highest[cuts - 1] + lowest[cuts]) / 2.0
    # Fine bin b lies in coarse bin (number of cuts <= b).
    coarse_of_fine = np.searchsorted(cuts, np.arange(n_fine), side="right")
    return coarse_of_fine[fine].astype(np.int64), cut_values


def discretise(x: np.ndarray, y: np.ndarray, n_classes: int, method: str = "mdl",
               bins: int = 10, max_candidates: int | None = 1024) -> np.ndarray:
    """Integer bin codes of a finite feature x for the named method (see the module docstring)."""
    x = np.asarray(x, dtype=np.float64)
    if method == "mdl":
        return mdl_codes(x, y, n_classes, max_candidates)[0]
    if method == "equal_frequency":
        return _codes_from_edges(x, _quantile_edges(np.sort(x), bins))
    if method == "unique":
        return np.unique(x, return_inverse=True)[1].astype(np.int64)
    raise ValueError(f"unknown discretisation {method!r}; known: {METHODS}")


def feature_tables(data: Prepared, method: str = "mdl", bins: int = 10,
                   max_candidates: int | None = 1024) -> Iterator[np.ndarray]:
    """The (bin x class) contingency table of each feature of `data`, in column order."""
    for j in range(len(data.names)):
        codes = discretise(data.X[:, j], data.y, data.n_classes, method, bins, max_candidates)
        yield contingency(codes, data.y, data.n_classes)
