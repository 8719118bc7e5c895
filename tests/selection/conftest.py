"""Synthetic feature tables with known informative and pure-noise columns."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

INFORMATIVE = ("height_difference_k100", "planarity_k100", "verticality_k100")
NOISE = ("linearity_k100", "sphericity_k100", "omnivariance_k100")


def make_table(n: int, n_classes: int = 4, seed: int = 0):
    """Three informative features (class-dependent in different ways) and three noise features
    with unlike marginals (uniform, normal, log-normal), float32 like real feature tables."""
    rng = np.random.default_rng(seed)
    y = rng.integers(0, n_classes, n)
    cols = {
        INFORMATIVE[0]: 1.0 * y + rng.normal(0, 0.4, n),               # ordered classes
        INFORMATIVE[1]: 2.0 * (y % 2) + rng.normal(0, 0.5, n),         # odd vs even
        INFORMATIVE[2]: np.where(y == 0, 3.0, 0.0) + rng.normal(0, 0.6, n),  # one class apart
        NOISE[0]: rng.random(n),
        NOISE[1]: rng.normal(0, 1, n),
        NOISE[2]: rng.lognormal(0, 1, n),
    }
    order = [INFORMATIVE[1], NOISE[0], INFORMATIVE[0], NOISE[1], NOISE[2], INFORMATIVE[2]]
    return pa.table({k: cols[k].astype(np.float32) for k in order}), y


@pytest.fixture
def informative_table():
    return make_table


@pytest.fixture
def column_names():
    return INFORMATIVE, NOISE
