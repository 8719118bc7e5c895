"""The shared contracts of the feature layer: column names (built and parsed in one place) and
the one reader of a tile's core points, which every consumer uses."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss.errors import CloudFormatError, ConfigError
from pcss.features import column_names, compute_features
from pcss.features.columns import (column, radius_spec, scale_columns, scale_of, spec_columns,
                                   split_column)
from pcss.features.reader import read_tile_points
from pcss.io import canonical
from pcss.io.tiles import core_mask


def test_names_round_trip_through_build_and_parse():
    for spec in ("r0.5-1-1.5-2-3", "k100-d0.5", "m30-d0.5"):
        for name in spec_columns(spec, ["planarity", "height", "verticality"]):
            feature, scale = split_column(name)
            assert column(feature, scale) == name or feature == "neighbours"
    assert column("height", "r1") == "height" and column("planarity", "k100") == "planarity_k100"
    assert split_column("height_difference_k100") == ("height_difference", "k100")
    assert scale_columns(1.5, ["planarity", "height"]) == ["planarity_r1.5", "height"]
    assert scale_of("k100-d0.5") == "k100" and scale_of("r0.5") == "r0.5"
    with pytest.raises(ConfigError, match="several scales"):
        scale_of("r0.5-1")
    assert radius_spec(["planarity_r1.5", "height", "linearity_r1"]) == ["r1-1.5"]
    with pytest.raises(ValueError, match="k100"):
        radius_spec(["planarity_k100"])


def test_compute_features_writes_exactly_the_owned_names():
    xyz = np.random.default_rng(0).random((300, 3))
    out = compute_features(xyz, "r0.5-1", ["planarity", "height"])
    assert list(out) == column_names("r0.5-1", ["planarity", "height"]) == \
        ["height", "neighbours_r0.5", "planarity_r0.5", "neighbours_r1", "planarity_r1"]


def _tile(tmp_path, core, classes, z_offset=0.0):
    n = len(core)
    tile = canonical.with_metadata(pa.table({
        "x": np.arange(n, dtype=np.float64), "y": np.zeros(n), "z": np.arange(n) * 0.5,
        "class": np.asarray(classes, np.int32), "core": np.asarray(core, np.uint8)}),
        {"offset": [0.0, 0.0, z_offset]})
    feats = pa.table({"planarity_r1": np.linspace(0, 1, n).astype(np.float32)})
    pq.write_table(tile, tmp_path / "tile.parquet")
    pq.write_table(feats, tmp_path / "feats.parquet")
    return tmp_path / "feats.parquet", tmp_path / "tile.parquet"


def test_reader_returns_core_rows_in_tile_order_with_height_from_the_tile(tmp_path):
    core = [1, 0, 1, 1, 0, 1]
    feats, tile = _tile(tmp_path, core, [0, 1, 2, -1, 0, 1], z_offset=100.0)
    points = read_tile_points(feats, tile, ["planarity_r1", "height"], with_xyz=True)
    assert points.rows.tolist() == [0, 2, 3, 5] and points.tile_rows == 6 and len(points) == 4
    assert points.classes.tolist() == [0, 2, -1, 1]       # ignored points are the caller's to drop
    assert points.values[:, 0] == pytest.approx(np.linspace(0, 1, 6)[[0, 2, 3, 5]])
    assert points.values[:, 1].tolist() == [100.0, 101.0, 101.5, 102.5]   # z + offset
    assert points.xyz[:, 0].tolist() == [0, 2, 3, 5]
    assert points.table().column_names == ["planarity_r1", "height"]


def test_reader_errors_name_the_file(tmp_path):
    feats, tile = _tile(tmp_path, [1, 1, 1], [0, 1, 2])
    with pytest.raises(CloudFormatError, match="feats.parquet: feature table has no column 'linearity_r1'"):
        read_tile_points(feats, tile, ["linearity_r1"])
    with pytest.raises(CloudFormatError, match="tile.parquet: the cloud tile has no 'label' column"):
        read_tile_points(feats, tile, ["planarity_r1"], label="label")
    short = pa.table({"planarity_r1": np.zeros(2, np.float32)})
    with pytest.raises(CloudFormatError, match="feature table has 2 rows, its tile 3"):
        read_tile_points(short, tile, ["planarity_r1"])
    (tmp_path / "bad.parquet").write_bytes(b"not parquet")
    with pytest.raises(CloudFormatError, match="bad.parquet: not a readable feature table"):
        read_tile_points(tmp_path / "bad.parquet", tile, ["planarity_r1"])


def test_core_mask_of_a_whole_cloud_is_every_point():
    assert core_mask(pa.table({"x": [1.0, 2.0]})).tolist() == [True, True]
    assert core_mask(pa.table({"x": [1.0, 2.0], "core": np.array([0, 1], np.uint8)})).tolist() == [False, True]
