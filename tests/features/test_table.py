"""feature_table: row-aligned float32 features, int32 counts, the spec in the metadata."""

import json

import numpy as np
import pyarrow as pa
import pytest

from pcss.features import compute_features, feature_table
from pcss.io import canonical


@pytest.fixture()
def tile():
    rng = np.random.default_rng(4)
    n = 3000
    xyz = np.column_stack([rng.uniform(0, 5, n), rng.uniform(0, 5, n), rng.normal(0, 0.05, n)])
    return canonical.make_table(
        {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
         "intensity": rng.uniform(0, 255, n).astype(np.float32),
         "class": rng.integers(0, 3, n)},
        {"dataset": "demo", "source": "demo.las", "unit": "metre",
         "offset": [1000.0, 2000.0, 50.0]})


def test_feature_table_is_row_aligned_with_its_tile(tile):
    out = feature_table(tile, "r0.5-1", threads=2)
    assert out.num_rows == tile.num_rows
    assert out.schema.field("neighbours_r0.5").type == pa.int32()
    for name in out.column_names:
        if not name.startswith("neighbours_"):
            assert out.schema.field(name).type == pa.float32(), name
    xyz = np.column_stack([tile.column(c).to_numpy() for c in "xyz"])
    direct = compute_features(xyz, "r0.5-1", offset=(0.0, 0.0, 50.0))
    assert out.column_names == list(direct)
    for name, values in direct.items():
        np.testing.assert_array_equal(out.column(name).to_numpy(), values, err_msg=name)
    # height is the elevation: z plus the tile's z offset
    np.testing.assert_allclose(out.column("height").to_numpy(), xyz[:, 2] + 50.0, rtol=1e-6)


def test_feature_table_metadata_names_the_neighbourhood(tile):
    out = feature_table(tile, "k30-d0.5", ["planarity", "range", "intensity"])
    meta = json.loads(out.schema.metadata[b"pcss"])
    assert meta["neighbourhood"]["spec"] == "k30-d0.5"
    assert meta["neighbourhood"]["kind"] == "knn" and meta["neighbourhood"]["count"] == 30
    assert meta["features"] == ["planarity", "range", "intensity"]
    assert meta["points"] == tile.num_rows
    assert meta["source"]["dataset"] == "demo"
    assert meta["covariance_divisor"] == "n"
    np.testing.assert_array_equal(out.column("intensity").to_numpy(),
                                  tile.column("intensity").to_numpy())


def test_range_and_query_mask(tile):
    mask = np.zeros(tile.num_rows, bool)
    mask[::3] = True
    out = feature_table(tile, "r1", ["range", "linearity"], query_mask=mask,
                        sensor_origin=(1.0, 1.0, 0.0))
    assert out.num_rows == mask.sum()
    xyz = np.column_stack([tile.column(c).to_numpy() for c in "xyz"])[mask]
    np.testing.assert_allclose(out.column("range").to_numpy(),
                               np.linalg.norm(xyz - [1.0, 1.0, 0.0], axis=1), rtol=1e-6)


def test_intensity_needs_its_column():
    t = canonical.make_table({"x": [0.0, 1.0], "y": [0.0, 0.0], "z": [0.0, 0.0]})
    with pytest.raises(ValueError, match="intensity"):
        feature_table(t, "r1", ["intensity"])
