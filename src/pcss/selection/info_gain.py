"""Information Gain (thesis eq. 4.1) of each feature about the class, on discretised features.

Eq. 4.1 is written for a binary term t (present / absent); for a feature discretised into bins
v it generalises to IG = H(C) - sum_v P(v) H(C | v), in bits. Discretisation: see
``pcss.selection.discretise`` (Fayyad-Irani MDL by default, as WEKA's InfoGainAttributeEval).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from pcss.selection.data import FeatureInput, Scores, make_scores, prepare
from pcss.selection.discretise import entropy_bits, feature_tables


def information_gain_of_table(table: np.ndarray) -> float:
    """IG in bits from a (bin x class) count table."""
    table = np.asarray(table, dtype=np.float64)
    n = table.sum()
    prior = float(entropy_bits(table.sum(axis=0)))
    conditional = float((table.sum(axis=1) / n) @ entropy_bits(table))
    # Clamp rounding noise: IG is never negative.
    return max(prior - conditional, 0.0)


def info_gain(features: FeatureInput, classes: Any, *, columns: Sequence[str] | None = None,
              ignore_class: int | None = None, discretisation: str = "mdl", bins: int = 10,
              max_candidates: int | None = 1024, source: Any = None) -> Scores:
    """Information Gain (bits) of every feature column; see the module docstring."""
    data = prepare(features, classes, columns, ignore_class, source)
    tables = feature_tables(data, discretisation, bins, max_candidates)
    values = np.array([information_gain_of_table(t) for t in tables])
    return make_scores("ig", data, values, discretisation=discretisation, bins=bins,
                       max_candidates=max_candidates)
