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
