"""Features on tiles equal the whole cloud's; `pcss features` writes Parquet and LAS."""

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss import io
from pcss.cli import main
from pcss.datasets.tiling import stitch, tile_stream
from pcss.io.tiles import tile_paths
from pcss.errors import ConfigError
from pcss.features import compute_features
from pcss.features.tiles import NOT_COMPUTED, check_buffer, tile_feature_table
from pcss.io.parquet import read_parquet

SPEC = "r0.5-1"


def _cloud(n=6000, seed=3):
    rng = np.random.default_rng(seed)
    xyz = rng.uniform([0, 0, 0], [12, 12, 1.5], size=(n, 3))
    xyz[: n // 2, 2] = 0.02 * rng.standard_normal(n // 2)  # half of it a ground plane
    return io.make_table({"x": xyz[:, 0] + 500000.0, "y": xyz[:, 1] + 5000000.0, "z": xyz[:, 2]})


def test_features_on_tiles_equal_the_whole_cloud(tmp_path):
    cloud = _cloud()
    tile_stream([cloud.slice(0, 2500), cloud.slice(2500)], tmp_path, size=4.0, buffer=1.0)
    xyz = np.column_stack([cloud.column(c).to_numpy() for c in "xyz"])
    whole = compute_features(xyz, SPEC)
    tiles = [read_parquet(p) for p in tile_paths(tmp_path)]
    per_tile = []
    for tile in tiles:
        feats = tile_feature_table(tile, SPEC)
        assert feats.num_rows == tile.num_rows                     # row-aligned with its tile
        buffer = tile.column("core").to_numpy() == 0
        assert np.all(feats.column("neighbours_r1").to_numpy()[buffer] == NOT_COMPUTED)
        assert np.all(np.isnan(feats.column("planarity_r1").to_numpy()[buffer]))
        per_tile.append(io.make_table({**{c: tile.column(c) for c in tile.column_names}, **{
            c: feats.column(c).to_numpy().astype(np.float64) for c in feats.column_names}}))
    stitched = stitch(per_tile)
    for name, values in whole.items():
        got = stitched.column(name).to_numpy()
        if name.startswith("neighbours"):
            assert np.array_equal(got, values), name
        else:
            # Each tile centres its own coordinates, so sums differ in the last bits; a cube root
            # (omnivariance) turns a planar λ3 of 1e-17 vs 0 into 2e-6 vs 0: hence atol 1e-5.
            np.testing.assert_allclose(got, values, rtol=1e-4, atol=1e-5, equal_nan=True, err_msg=name)


def test_progress_counts_every_core_point_once(tmp_path, monkeypatch):
    from pcss.features import compute

    monkeypatch.setattr(compute, "CHUNK", 200)      # several chunks per tile
    cloud = _cloud()
    tile_stream([cloud], tmp_path, size=6.0, buffer=1.0)
    tile = max((read_parquet(p) for p in tile_paths(tmp_path)), key=lambda t: t.num_rows)
    steps: list[int] = []
    tile_feature_table(tile, SPEC, progress=steps.append)
    core = int(tile.column("core").to_numpy().astype(bool).sum())
    assert len(steps) > 1 and sum(steps) == core < tile.num_rows


def test_a_neighbourhood_wider_than_the_buffer_is_refused():
    check_buffer("r0.5-1-1.5-2-3", 3.0)
    check_buffer("k100-d0.5", 3.0)
    with pytest.raises(ConfigError, match="buffer"):
        check_buffer("r0.5-5", 3.0)


def test_cli_writes_a_feature_table_and_a_las_with_extra_fields(tmp_path):
    cloud = _cloud(2000)
    cloud = cloud.append_column("label", pa.array(np.arange(2000, dtype=np.int32) % 3 + 1000))
    src = tmp_path / "in.parquet"
    io.write(cloud, src)
    assert main(["features", str(src), str(tmp_path / "f.parquet"), "--radii", "0.5", "1",
                 "--features", "planarity", "verticality"]) == 0
    table = pq.read_table(tmp_path / "f.parquet")
    assert table.column_names == ["neighbours_r0.5", "planarity_r0.5", "verticality_r0.5",
                                  "neighbours_r1", "planarity_r1", "verticality_r1"]
    assert table.num_rows == 2000
    assert main(["features", str(src), str(tmp_path / "out.laz"), "--knn", "20", "--max-dist", "0.5",
                 "--features", "linearity"]) == 0
    las = io.read(tmp_path / "out.laz")
    assert las.num_rows == 2000
    assert "linearity_k20" in las.column_names
    assert np.array_equal(las.column("label").to_numpy(), cloud.column("label").to_numpy())


def test_cli_without_a_neighbourhood_fails_clearly(tmp_path, capsys):
    assert main(["features", "in.las", str(tmp_path / "f.parquet")]) == 2
    assert "--radii" in capsys.readouterr().err
