"""Superpoint Graph's partition (``pcss.points.partition``): voxel nodes, the four geometric
features, and superpoints that keep to a tile's core."""

from __future__ import annotations

import numpy as np
import pytest

from pcss.points.cutpursuit import CutPursuitConfig
from pcss.points.partition import PartitionConfig, geometric_features, partition_cloud, voxelise


def test_points_of_one_voxel_share_a_node_and_core_and_buffer_never_do():
    xyz = np.array([[0.01, 0.01, 0.0], [0.02, 0.03, 0.01], [0.3, 0.0, 0.0], [0.015, 0.02, 0.0]])
    vox = voxelise(xyz, 0.05)
    assert len(vox.xyz) == 2 and vox.of_point[0] == vox.of_point[1] == vox.of_point[3]
    np.testing.assert_allclose(vox.xyz[vox.of_point[0]], xyz[[0, 1, 3]].mean(axis=0))
    split = voxelise(xyz, 0.05, group=np.array([1, 1, 1, 0]))
    assert len(split.xyz) == 3 and split.of_point[3] != split.of_point[0]


def _plane(rng, n, normal_axis, offset=0.0):
    pts = rng.uniform(0, 4, size=(n, 3))
    pts[:, normal_axis] = offset + rng.normal(scale=0.002, size=n)
    return pts


def test_the_features_tell_a_floor_a_wall_and_a_wire_apart():
    rng = np.random.default_rng(0)
    floor = _plane(rng, 3000, 2)
    wall = _plane(rng, 3000, 0)
    wire = np.column_stack([rng.uniform(0, 4, 500), np.full(500, 2.0), np.full(500, 3.0)]) \
        + rng.normal(scale=0.002, size=(500, 3))
    lin, plan, scat, vert = geometric_features(np.concatenate([floor, wall, wire]), 45).T
    f, w, l = slice(0, 3000), slice(3000, 6000), slice(6000, 6500)
    # on an isotropic patch of 46 points √λ2/√λ1 is ~0.8-0.9, so planarity is ~0.8 (median)
    for plane in (f, w):
        assert np.median(plan[plane]) > 0.7 > 0.3 > np.median(lin[plane])
    assert np.median(lin[l]) > 0.9
    assert np.median(vert[f]) < 0.1 < 0.5 < np.median(vert[w])
    assert all(np.median(scat[s]) < 0.1 for s in (f, w, l))   # (high only at the fold)


def test_a_floor_and_a_wall_become_pure_superpoints_inside_the_core_only():
    rng = np.random.default_rng(1)
    xyz = np.concatenate([_plane(rng, 4000, 2), _plane(rng, 4000, 0)])
    truth = np.repeat([0, 1], 4000)
    core = xyz[:, 1] < 3.0                       # y >= 3 m: the buffer
    config = PartitionConfig(voxel=0.05, cut_pursuit=CutPursuitConfig(reg_strength=0.5))
    result = partition_cloud(xyz, config, core=core)
    sp = result.superpoint
    assert np.all(sp[~core] == -1) and np.all(sp[core] >= 0)
    assert 2 <= result.partition.n_components <= 20
    # each superpoint holds one surface (the fold where they meet may go either way)
    for k in np.unique(sp[core]):
        counts = np.bincount(truth[sp == k], minlength=2)
        assert counts.max() >= 0.95 * counts.sum(), (k, counts)


def test_an_empty_or_single_point_cloud_is_partitioned_without_error():
    for n in (0, 1):
        result = partition_cloud(np.zeros((n, 3)))
        assert len(result.superpoint) == n
        assert result.partition.n_components == n


@pytest.mark.parametrize("voxel", [0.0, 0.1])
def test_every_point_gets_the_superpoint_of_its_node(voxel):
    rng = np.random.default_rng(2)
    xyz = _plane(rng, 2000, 2)
    result = partition_cloud(xyz, PartitionConfig(voxel=voxel))
    np.testing.assert_array_equal(result.superpoint, result.partition.components[result.voxels.of_point])


def _tile_table(rng):
    from pcss.io import canonical
    xyz = np.concatenate([_plane(rng, 3000, 2), _plane(rng, 3000, 0)])
    core = (xyz[:, 1] < 3.0).astype(np.uint8)
    return canonical.make_table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "class": np.zeros(len(xyz), np.int64),
                                 "point_index": np.arange(len(xyz)), "core": core})


def test_a_part_folder_holds_each_tiles_superpoints_with_its_record(tmp_path):
    import pyarrow.parquet as pq

    from pcss.features.sets import check_pair
    from pcss.io import canonical
    from pcss.io.parquet import write_parquet
    from pcss.points.partition import RECORD_SPEC, write_superpoint_part
    rng = np.random.default_rng(3)
    files = []
    for name in ("0_0", "1_0"):
        write_parquet(_tile_table(rng), tmp_path / "tiles" / f"{name}.parquet")
        files.append(tmp_path / "tiles" / f"{name}.parquet")
    config = PartitionConfig.from_dict({"voxel": 0.05, "reg_strength": 0.5})
    written = write_superpoint_part(files, tmp_path / "part0", config)
    assert [p.name for p in written] == ["0_0.parquet", "1_0.parquet"]
    for table_file, tile_file in zip(written, files):
        check_pair(table_file, tile_file, spec=RECORD_SPEC, points=True)      # whole, and this tile's
        table = pq.read_table(table_file)
        core = pq.read_table(tile_file).column("core").to_numpy().astype(bool)
        sp = table.column("superpoint").to_numpy()
        assert np.all(sp[~core] == -1) and np.all(sp[core] >= 0)
        meta = canonical.metadata(table)
        assert meta["superpoints"] == sp.max() + 1 and meta["partition"]["cut_pursuit"]["reg_strength"] == 0.5
    with pytest.raises(TypeError, match="voxels"):
        PartitionConfig.from_dict({"voxels": 0.1})


def test_nodes_follow_a_morton_curve_so_that_neighbours_are_near_in_memory():
    from pcss.points.partition import morton_order
    grid = np.stack(np.meshgrid(*[np.arange(16.0)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    shuffled = grid[np.random.default_rng(0).permutation(len(grid))]
    ordered = shuffled[morton_order(shuffled)]
    steps = np.linalg.norm(np.diff(ordered, axis=0), axis=1)
    assert np.median(steps) == 1.0 and steps.mean() < 2.0      # shuffled: ~11 cells apart
    assert sorted(map(tuple, ordered)) == sorted(map(tuple, grid))
