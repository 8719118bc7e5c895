"""Multiscale geometric features: one neighbour search for every scale, numba kernels.

    from pcss.features import compute_features, feature_table, Neighbourhood
    cols = compute_features(xyz, "r0.5-1-1.5-2-3", threads=4)

``registry`` lists every feature with its formula, reference and NaN rule (and where the
thesis's printed formulas differ); ``neighbourhoods`` the three neighbourhood kinds;
``columns`` builds and parses every feature-table column name; ``reader`` is the one reader of
a tile's core points with their feature columns and class, for every consumer.
"""

from pcss.lazy import lazy_names

# Each name's module, imported on first use (PEP 562): ``pcss.features.columns`` or ``.sets``
# (every classic and report job, the Snakefile) need neither numba nor the kernels.
_HOMES = {"column_names": "compute", "compute_features": "compute", "feature_table": "compute",
          "Neighbourhood": "neighbourhoods", "FEATURES": "registry", "GEOMETRIC": "registry",
          "RANGE_IMAGE": "registry"}
__getattr__, __dir__ = lazy_names(__name__, globals(), _HOMES)


__all__ = ["FEATURES", "GEOMETRIC", "RANGE_IMAGE", "Neighbourhood", "column_names",
           "compute_features", "feature_table"]
