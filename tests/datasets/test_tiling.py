"""Tiling: stitch is exact, cores partition the cloud, buffers hold every neighbour, streaming is
bounded, and failures leave nothing that looks complete."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from scipy.spatial import cKDTree

from pcss.datasets import tiling
from pcss.datasets.tiling import TileGrid, stitch, tile_stream
from pcss.io.tiles import core_mask, read_manifest, tile_paths
from pcss.errors import CloudFormatError
from pcss.io import make_table, read

SIZE, BUFFER = 10.0, 2.0


def random_cloud(n: int = 12_000, seed: int = 0) -> pa.Table:
    """Points over [-35, 35)² (negative cells), a tenth snapped onto cell edges and buffer lines."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-35.0, 35.0, size=(n, 2))
    snap = rng.random((n, 2)) < 0.1
    # Integers: exact tile edges (multiples of 10) and exact buffer distances (edge ± 2).
    xy[snap] = rng.integers(-35, 35, size=int(snap.sum())).astype(float)
    columns = {
        "x": xy[:, 0], "y": xy[:, 1], "z": rng.uniform(0.0, 0.5, n),
        "intensity": rng.random(n).astype(np.float32),
        "label": rng.integers(0, 9, n).astype(np.int32),
        "red": rng.integers(0, 65535, n).astype(np.uint16),
        "extra": rng.integers(-100, 100, n).astype(np.int16),
    }
    return make_table(columns, {"dataset": "synthetic", "source": "memory", "unit": "m"})


def chunks_of(table: pa.Table, rows: int):
    for start in range(0, table.num_rows, rows):
        yield table.slice(start, rows)


def tile_tables(out: Path) -> list[pa.Table]:
    return [read(p) for p in tile_paths(out)]


@pytest.fixture(scope="module")
def tiled(tmp_path_factory):
    cloud = random_cloud()
    out = tmp_path_factory.mktemp("tiles")
    # An empty chunk in the middle, as a reader may yield.
    chunks = [*chunks_of(cloud.slice(0, 5000), 1700), cloud.slice(0, 0), *chunks_of(cloud.slice(5000), 2300)]
    # Origin at 0 so half the cells have negative indices.
    manifest = tile_stream(chunks, out, SIZE, BUFFER, origin=(0.0, 0.0), flush_points=4000)
    return cloud, out, manifest


def test_stitch_returns_the_original_cloud_exactly(tiled):
    cloud, out, _ = tiled
    back = stitch(tile_paths(out))
    assert back.schema.remove_metadata() == cloud.schema.remove_metadata()
    assert back.equals(cloud)
    assert read_manifest(out)["metadata"]["dataset"] == "synthetic"


def test_every_point_is_in_exactly_one_core(tiled):
    cloud, out, manifest = tiled
    cores = np.concatenate([t.column("point_index").to_numpy()[core_mask(t)] for t in tile_tables(out)])
    assert np.array_equal(np.sort(cores), np.arange(cloud.num_rows))
    assert sum(t["core_points"] for t in manifest["tiles"]) == manifest["points"] == cloud.num_rows


def test_core_is_half_open_and_buffer_is_inclusive(tiled):
    cloud, out, _ = tiled
    x, y = cloud.column("x").to_numpy(), cloud.column("y").to_numpy()
    for table in tile_tables(out):
        x0, y0, x1, y1 = tiling.metadata(table)["tile"]["bounds"]
        index = table.column("point_index").to_numpy()
        assert np.all(np.diff(index) > 0), "rows in source order"
        core = (x >= x0) & (x < x1) & (y >= y0) & (y < y1)
        near = (x >= x0 - BUFFER) & (x <= x1 + BUFFER) & (y >= y0 - BUFFER) & (y <= y1 + BUFFER)
        assert np.array_equal(index[core_mask(table)], np.flatnonzero(core))
        assert np.array_equal(index, np.flatnonzero(near))
    # The snapped points really do sit on edges and at exactly `buffer` from them.
    assert np.any(x % SIZE == 0) and np.any(x % SIZE == SIZE - BUFFER)


def test_tiles_written_are_exactly_the_cells_with_core_points(tiled):
    cloud, out, manifest = tiled
    grid = TileGrid(SIZE, manifest["origin"])
    ix, iy = grid.cells(cloud.column("x").to_numpy(), 0), grid.cells(cloud.column("y").to_numpy(), 1)
    expected = {grid.tile_id(a, b) for a, b in set(zip(ix.tolist(), iy.tolist()))}
    assert {t["id"] for t in manifest["tiles"]} == expected
    assert any(i < 0 for t in manifest["tiles"] for i in t["index"])
    assert sorted(p.name for p in out.iterdir()) == sorted([tiling.MANIFEST, *(f"{i}.parquet" for i in expected)])


@pytest.mark.parametrize("radius", [0.7, BUFFER])
def test_neighbourhood_counts_on_tiles_equal_the_whole_cloud(tiled, radius):
    cloud, out, _ = tiled
    xyz = np.column_stack([cloud.column(c).to_numpy() for c in "xyz"])
    whole = cKDTree(xyz).query_ball_point(xyz, radius, return_length=True)
    per_tile = np.full(cloud.num_rows, -1)
    for table in tile_tables(out):
        pts = np.column_stack([table.column(c).to_numpy() for c in "xyz"])
        core = core_mask(table)
        counts = cKDTree(pts).query_ball_point(pts[core], radius, return_length=True)
        per_tile[table.column("point_index").to_numpy()[core]] = counts
    assert whole.mean() > 3, "the test cloud must have real neighbourhoods"
    assert np.array_equal(per_tile, whole)


def test_fixed_origin_gives_stable_ids_and_exact_edges(tmp_path):
    xs = np.array([-0.5, 0.0, 9.999, 10.0, 12.0, 12.001, -2.0, 25.0])
    cloud = make_table({"x": xs, "y": np.full(xs.size, 5.0), "z": np.zeros(xs.size)})
    manifest = tile_stream([cloud], tmp_path, SIZE, BUFFER, origin=(0.0, 0.0))
    tiles = {t["id"]: t for t in manifest["tiles"]}
    assert set(tiles) == {"-1_0", "0_0", "1_0", "2_0"}
    table = read(tmp_path / "0_0.parquet")
    # Core [0, 10); buffer to 12.0 inclusive, so 12.001 is out and -2.0 is in.
    assert table.column("x").to_pylist() == [-0.5, 0.0, 9.999, 10.0, 12.0, -2.0]
    assert table.column("core").to_pylist() == [0, 1, 1, 0, 0, 0]
    meta = tiling.metadata(table)["tile"]
    assert meta == {"id": "0_0", "index": [0, 0], "bounds": [0.0, 0.0, 10.0, 10.0], "size": SIZE,
                    "buffer": BUFFER, "origin": [0.0, 0.0]}


def test_default_origin_is_first_chunk_min_floored(tmp_path):
    cloud = make_table({"x": [-13.0, 4.0], "y": [27.5, 31.0], "z": [0.0, 0.0]})
    assert tile_stream([cloud], tmp_path, SIZE, 0.0)["origin"] == [-20.0, 20.0]


def test_buffer_wider_than_a_tile(tmp_path):
    cloud = random_cloud(3000, seed=3)
    manifest = tile_stream(chunks_of(cloud, 700), tmp_path, 4.0, 9.0)
    x, y = cloud.column("x").to_numpy(), cloud.column("y").to_numpy()
    for path in tile_paths(tmp_path):
        table = read(path)
        x0, y0, x1, y1 = tiling.metadata(table)["tile"]["bounds"]
        near = (x >= x0 - 9) & (x <= x1 + 9) & (y >= y0 - 9) & (y <= y1 + 9)
        assert np.array_equal(table.column("point_index").to_numpy(), np.flatnonzero(near))
    assert stitch(tile_paths(tmp_path)).equals(cloud)
    assert len(manifest["tiles"]) > 100


def test_many_chunks_spill_to_part_files_and_buffer_stays_under_threshold(tmp_path):
    cloud = random_cloud(8000, seed=1)
    seen_parts = []

    def chunks():
        for chunk in chunks_of(cloud, 250):
            yield chunk
            # Between chunks the spill folder is the only thing in out_dir.
            scratch = [p for p in tmp_path.iterdir() if p.name.startswith(".tiling-")]
            seen_parts.append(len(list(scratch[0].glob("part-*.arrow"))))

    manifest = tile_stream(chunks(), tmp_path, SIZE, BUFFER, flush_points=1000)
    spill = manifest["spill"]
    assert 0 < spill["max_buffered_rows"] <= 1000
    assert spill["part_files"] >= cloud.num_rows // 1000
    assert max(seen_parts) >= 5
    assert stitch(tile_paths(tmp_path)).equals(cloud)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_chunk_larger_than_threshold_goes_straight_to_disk(tmp_path):
    cloud = random_cloud(3000, seed=2)
    manifest = tile_stream(chunks_of(cloud, 1500), tmp_path, SIZE, BUFFER, flush_points=100)
    assert manifest["spill"]["max_buffered_rows"] == 0
    assert stitch(tile_paths(tmp_path)).equals(cloud)


def test_failure_mid_stream_leaves_no_manifest_and_no_temp_files(tmp_path):
    cloud = random_cloud(3000)
    (tmp_path / tiling.MANIFEST).write_text("{}")  # an earlier run's: must not survive

    def failing():
        yield from chunks_of(cloud.slice(0, 2000), 500)
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        tile_stream(failing(), tmp_path, SIZE, BUFFER, flush_points=600)
    assert list(tmp_path.iterdir()) == []


def test_failure_while_writing_tiles_removes_this_runs_tiles(tmp_path, monkeypatch):
    written = []
    real = tiling.write_parquet

    def flaky(table, path):
        if len(written) == 3:
            raise OSError("quota exceeded")
        real(table, path)
        written.append(path)

    monkeypatch.setattr(tiling, "write_parquet", flaky)
    with pytest.raises(OSError, match="quota"):
        tile_stream(chunks_of(random_cloud(3000), 1000), tmp_path, SIZE, BUFFER)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(CloudFormatError, match="manifest"):
        read_manifest(tmp_path)


def test_rerun_replaces_stale_tiles(tmp_path):
    tile_stream([random_cloud(2000)], tmp_path, SIZE, BUFFER)
    small = make_table({"x": [1.0], "y": [1.0], "z": [0.0]})
    manifest = tile_stream([small], tmp_path, SIZE, BUFFER, origin=(0.0, 0.0))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["0_0.parquet", tiling.MANIFEST]
    assert json.loads((tmp_path / tiling.MANIFEST).read_text()) == manifest


def test_progress_callback_sees_points_then_tiles(tmp_path):
    calls = []
    cloud = random_cloud(2000)
    tile_stream(chunks_of(cloud, 500), tmp_path, SIZE, BUFFER, total_points=2000,
                progress=lambda stage, done, total: calls.append((stage, done, total)))
    points = [c for c in calls if c[0] == "points"]
    assert points[-1] == ("points", 2000, 2000) and len(points) == 4
    assert calls[-1][0] == "tiles" and calls[-1][1] == calls[-1][2]


def test_bad_input_is_refused(tmp_path):
    cloud = random_cloud(100)
    with pytest.raises(ValueError, match="size"):
        tile_stream([cloud], tmp_path, 0, 1)
    with pytest.raises(ValueError, match="buffer"):
        tile_stream([cloud], tmp_path, 10, -1)
    with pytest.raises(CloudFormatError, match="no points"):
        tile_stream([cloud.slice(0, 0)], tmp_path, 10, 1)
    with pytest.raises(CloudFormatError, match="reserved"):
        tile_stream([cloud.append_column("core", pa.array(np.ones(100, np.uint8)))], tmp_path, 10, 1)
    with pytest.raises(CloudFormatError, match="differ"):
        tile_stream([cloud, cloud.drop_columns(["extra"])], tmp_path, 10, 1)
    assert list(tmp_path.iterdir()) == []


def test_stitch_refuses_missing_or_repeated_tiles(tiled):
    _, out, _ = tiled
    paths = tile_paths(out)
    with pytest.raises(CloudFormatError, match="exactly once"):
        stitch(paths[1:])
    with pytest.raises(CloudFormatError, match="exactly once"):
        stitch([*paths, paths[0]])


def test_las_file_streamed_in_chunks_stitches_back_to_read(tmp_path):
    laspy = pytest.importorskip("laspy")
    rng = np.random.default_rng(5)
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales, header.offsets = np.full(3, 0.001), np.array([500_000.0, 4_500_000.0, 0.0])
    las = laspy.LasData(header)
    n = 5000
    las.x = 500_000 + rng.uniform(-40, 40, n)
    las.y = 4_500_000 + rng.uniform(-40, 40, n)
    las.z = rng.uniform(0, 5, n)
    las.classification = rng.integers(0, 9, n).astype(np.uint8)
    las.write(tmp_path / "cloud.las")
    manifest = tiling.tile_file(tmp_path / "cloud.las", tmp_path / "tiles", SIZE, BUFFER, chunk_points=700)
    assert manifest["points"] == n and manifest["origin"][0] % SIZE == 0
    assert stitch(tile_paths(tmp_path / "tiles")).equals(read(tmp_path / "cloud.las"))
