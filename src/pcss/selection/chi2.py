"""Chi² (thesis eq. 4.2) of each feature against the class, on discretised features.

chi2 = sum_i sum_j (A_ij - E_ij)^2 / E_ij over the contingency table of feature bins i and
classes j, E_ij = (row i total)(column j total) / N: the statistic of WEKA's
ChiSquaredAttributeEval, on the same MDL bins as Information Gain. Not
``sklearn.feature_selection.chi2``, which sums raw non-negative feature values per class
instead of counting points per bin.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from pcss.selection.data import FeatureInput, Scores, make_scores, prepare
from pcss.selection.discretise import feature_tables


def chi2_of_table(table: np.ndarray) -> float:
    """Pearson's chi² of a (bin x class) count table (empty rows and columns contribute 0)."""
    table = np.asarray(table, dtype=np.float64)
    expected = np.outer(table.sum(axis=1), table.sum(axis=0)) / table.sum()
    with np.errstate(divide="ignore", invalid="ignore"):
        cells = np.where(expected > 0, (table - expected) ** 2 / expected, 0.0)
    return float(cells.sum())


def chi_squared(features: FeatureInput, classes: Any, *, columns: Sequence[str] | None = None,
                ignore_class: int | None = None, discretisation: str = "mdl", bins: int = 10,
                max_candidates: int | None = 1024, source: Any = None) -> Scores:
    """Chi² of every feature column; see the module docstring."""
    data = prepare(features, classes, columns, ignore_class, source)
    tables = feature_tables(data, discretisation, bins, max_candidates)
    values = np.array([chi2_of_table(t) for t in tables])
    return make_scores("chi2", data, values, discretisation=discretisation, bins=bins,
                       max_candidates=max_candidates)
