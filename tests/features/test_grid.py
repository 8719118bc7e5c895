"""The column grid's order: by column, then by centred z, stable (ties keep the input order),
for short columns (insertion) and long ones (merge sort) alike."""

from __future__ import annotations

import numpy as np
import pytest

from pcss.features.kernels import build_grid


@pytest.mark.parametrize("h", [0.1, 1.0, 20.0])   # ~1, ~10s and hundreds of points a column
def test_grid_order_is_the_stable_sort_by_column_then_z(h):
    rng = np.random.default_rng(3)
    n = 20_000
    xyz = np.column_stack([rng.random(n) * 40, rng.random(n) * 40, np.round(rng.random(n) * 3, 1)])
    shift = xyz.min(axis=0)
    order, xs, ys, zs, start, nx, ny = build_grid(xyz, shift, h)
    c = xyz - shift
    keys = np.floor(c[:, 1] / h).astype(np.int64) * nx + np.floor(c[:, 0] / h).astype(np.int64)
    np.testing.assert_array_equal(order, np.lexsort((c[:, 2], keys)))
    np.testing.assert_array_equal(zs, c[order, 2])
    assert start[-1] == n and np.all(np.diff(start) >= 0)


@pytest.mark.parametrize("zeros", [(0.0, -0.0), (-0.0, 0.0), (0.0, 0.0), (1.5, 1.5)])
def test_extremes_are_numpys_to_the_bit(zeros):
    """Column by column, and where an extreme is zero (its sign follows the order of the
    reduction) from numpy's axis-0 reduction itself."""
    from pcss.features.compute import _extremes

    rng = np.random.default_rng(5)
    xyz = rng.random((1000, 3)) * 10 + 1.5
    xyz[[17, 500], 0] = zeros            # the x minimum: zeros of both signs, in both orders
    xyz[[3, 900], 2] = [-z for z in zeros]
    lo, hi = _extremes(xyz)
    for got, want in ((lo, xyz.min(axis=0)), (hi, xyz.max(axis=0))):
        np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))
