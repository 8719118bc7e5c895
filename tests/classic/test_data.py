"""Training / test point sets: core points only, ignored and undefined points dropped and counted."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss.classic import CHAPTER2_FEATURES, chapter2_columns, point_set, sample
from pcss.features.columns import scale_columns, scale_name
from pcss.errors import ConfigError
from pcss.features import registry
from pcss.io import canonical


def test_chapter2_feature_list_is_table_2_2():
    # Table 2.2's 13 rows: nine eigen features, height (Z_i), roughness, NCR, volume density
    assert len(CHAPTER2_FEATURES) == 13
    assert set(CHAPTER2_FEATURES) <= set(registry.GEOMETRIC)
    assert "height" in CHAPTER2_FEATURES and "height_difference" not in CHAPTER2_FEATURES


def test_scale_columns():
    cols = chapter2_columns(1.5)
    assert cols[0] == "sum_of_eigenvalues_r1.5" and "height" in cols and len(cols) == 13
    assert all(c == "height" or c.endswith("_r1.5") for c in cols)
    assert scale_columns("r1", ["planarity", "scattering", "height"]) == \
        ["planarity_r1", "sphericity_r1", "height"]
    assert [scale_name(s) for s in (1, 1.0, "0.50", "r2", "k100")] == ["r1", "r1", "r0.5", "r2", "k100"]
    with pytest.raises(ConfigError, match="unknown feature 'planarty'"):
        scale_columns("r1", ["planarty"])
    with pytest.raises(ConfigError, match="cannot read scale"):
        scale_name("big")


def _tile(n, classes, core, z_offset=0.0):
    rng = np.random.default_rng(n)
    return canonical.make_table({"x": rng.random(n), "y": rng.random(n), "z": rng.random(n),
                                 "class": np.asarray(classes), "core": np.asarray(core, np.uint8)},
                                {"offset": [0.0, 0.0, z_offset]})


def _features(n, nan_rows=()):
    values = np.arange(n, dtype=np.float32)
    plan = values.copy()
    plan[list(nan_rows)] = np.nan
    return pa.table({"planarity_r1": plan, "linearity_r1": values * 2, "planarity_r2": values})


def test_point_set_drops_and_counts(tmp_path):
    # tile 0: point 1 is buffer, point 2 ignored, point 3 has NaN planarity at r1
    t0 = _tile(5, [0, 1, -1, 2, 1], [1, 0, 1, 1, 1], z_offset=100.0)
    f0 = _features(5, nan_rows=[3])
    # tile 1, from Parquet files: all core, one ignored
    t1 = _tile(3, [2, -1, 0], [1, 1, 1])
    pq.write_table(t1, tmp_path / "t1.parquet")
    pq.write_table(_features(3), tmp_path / "f1.parquet")
    ps = point_set([f0, tmp_path / "f1.parquet"], [t0, tmp_path / "t1.parquet"], "r1",
                   ["planarity", "linearity", "height"], with_xyz=True)
    assert ps.columns == ["planarity_r1", "linearity_r1", "height"]
    assert ps.dropped == {"non_core": 1, "ignored": 2, "undefined_features": 1}
    assert ps.y.tolist() == [0, 1, 2, 0]
    assert ps.X[:, 0].tolist() == [0, 4, 0, 2]
    # height = tile z + the tile's z offset (the feature tables here have no height column)
    z0 = t0.column("z").to_numpy()
    assert ps.X[:2, 2] == pytest.approx((z0[[0, 4]] + 100.0).astype(np.float32))
    assert ps.xyz.shape == (4, 3)


def test_point_set_at_another_scale_keeps_the_point_with_nan_elsewhere():
    t = _tile(5, [0, 1, 1, 2, 1], [1, 1, 1, 1, 1])
    ps = point_set([_features(5, nan_rows=[3])], [t], 2, ["planarity"])
    assert ps.dropped["undefined_features"] == 0 and len(ps) == 5


def test_point_set_errors_name_the_problem():
    t = _tile(4, [0, 1, 1, 2], [1, 1, 1, 1])
    with pytest.raises(ValueError, match="feature table has 5 rows, its tile 4"):
        point_set([_features(5)], [t], "r1", ["planarity"])
    with pytest.raises(ValueError, match="no column 'verticality_r1'"):
        point_set([_features(4)], [t], "r1", ["verticality"])


def test_sample_is_seeded_without_replacement_and_counts_the_rest():
    t = _tile(50, np.arange(50) % 3, np.ones(50))
    ps = point_set([_features(50)], [t], "r1", ["planarity"])
    a, b = sample(ps, 20, seed=7), sample(ps, 20, seed=7)
    assert np.array_equal(a.X, b.X) and len(a) == 20
    assert len(np.unique(a.X[:, 0])) == 20                    # no point drawn twice
    assert a.dropped["not_sampled"] == 30
    assert not np.array_equal(a.X, sample(ps, 20, seed=8).X)
    everything = sample(ps, 970_000, seed=7)                  # fewer points than asked: all
    assert len(everything) == 50 and everything.dropped["not_sampled"] == 0
    with pytest.raises(ConfigError, match="positive"):
        sample(ps, 0, seed=1)
