"""Multiscale geometric features: one neighbour search for every scale, numba kernels.

    from pcss.features import compute_features, feature_table, Neighbourhood
    cols = compute_features(xyz, "r0.5-1-1.5-2-3", threads=4)

``registry`` lists every feature with its formula, reference and NaN rule (and where the
thesis's printed formulas differ); ``neighbourhoods`` the three neighbourhood kinds;
``columns`` builds and parses every feature-table column name; ``reader`` is the one reader of
a tile's core points with their feature columns and class, for every consumer.
"""

from pcss.features.compute import column_names, compute_features, feature_table
from pcss.features.neighbourhoods import Neighbourhood
from pcss.features.registry import FEATURES, GEOMETRIC, RANGE_IMAGE

__all__ = ["FEATURES", "GEOMETRIC", "RANGE_IMAGE", "Neighbourhood", "column_names",
           "compute_features", "feature_table"]
