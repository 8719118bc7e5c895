"""The synthetic demo scenes: deterministic, complete (every class), at the configured density.

Configs are smaller than the defaults (short streets, small blocks) but keep the default
densities, so the density checks test the default scan plans.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import plyfile
import pytest

from pcss import io
from pcss.datasets.synthetic import (ALS_CLASSES, MLS_CLASSES, AlsConfig, FramesConfig, MlsConfig,
                                     build_street_scene, generate_als, generate_frames, generate_mls)
from pcss.errors import ConfigError

SMALL_ALS = dict(length=100.0, width=60.0)          # default density 20 pulses/m²
SMALL_STREET = dict(length=8.0, n_segments=2)       # default density 1000 points/m² near the track
UTILITY_LINE = 5


def _bytes(files: list[Path], root: Path) -> dict[str, bytes]:
    return {str(Path(f).relative_to(root)): Path(f).read_bytes() for f in files}


def _mls_label(table) -> np.ndarray:
    return table.column("label").to_numpy().astype(np.int64)


# ----------------------------------------------------------------------------- determinism

@pytest.mark.parametrize("generate, cfg", [
    (generate_als, AlsConfig(length=60.0, width=50.0, density=4.0)),
    (generate_mls, MlsConfig(length=3.0, n_segments=2)),
    (lambda cfg, seed, out: generate_frames(cfg, seed, out, street=MlsConfig(length=4.0, n_segments=2)),
     FramesConfig(n_frames=1, azimuth_steps=256)),
], ids=["als", "mls", "frames"])
def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path, generate, cfg):
    a = generate(cfg, 7, tmp_path / "a")
    b = generate(cfg, 7, tmp_path / "b")
    c = generate(cfg, 8, tmp_path / "c")
    first, second, other = _bytes(a, tmp_path / "a"), _bytes(b, tmp_path / "b"), _bytes(c, tmp_path / "c")
    assert first and first.keys() == second.keys() == other.keys()
    assert first == second
    assert all(first[k] != other[k] for k in first if k.endswith((".las", ".ply", ".bin")))


# ----------------------------------------------------------------------------- ALS

@pytest.fixture(scope="module")
def als(tmp_path_factory):
    cfg = AlsConfig(**SMALL_ALS)
    out = tmp_path_factory.mktemp("als")
    files = generate_als(cfg, 1, out)
    return cfg, files, {f.stem: io.read(f) for f in files}


def test_als_files_and_format(als):
    cfg, files, tables = als
    assert [f.name for f in files] == ["train.las", "test_area1.las", "test_area2.las"]
    for f, table in zip(files, tables.values()):
        las = io.metadata(table)["las"]
        assert (las["version"], las["point_format"]) == ("1.4", 6)
        x, y = table.column("x").to_numpy(), table.column("y").to_numpy()
        assert 316000 <= x.min() and x.max() < 316000 + cfg.length
        assert 234000 <= y.min() and y.max() < 234000 + cfg.width
        gps = table.column("gps_time").to_numpy()
        assert np.all(np.diff(gps) >= 0), "points are in acquisition order"
        assert np.abs(table.column("scan_angle").to_numpy()).max() <= cfg.max_scan_angle + 0.1
    # disjoint x-ranges: train | test_area1 | test_area2
    ranges = [(t.column("x").to_numpy().min(), t.column("x").to_numpy().max()) for t in tables.values()]
    assert ranges[0][1] < ranges[1][0] and ranges[1][1] < ranges[2][0]


def test_als_every_class_in_every_file(als):
    _, _, tables = als
    for name, table in tables.items():
        present = set(np.unique(table.column("label").to_numpy()).tolist())
        assert present == set(ALS_CLASSES), (name, set(ALS_CLASSES) - present)


def test_als_density_is_pulses_per_square_metre(als):
    # density = first returns (one per pulse) per m² of the region's ground-plane area
    cfg, _, tables = als
    for name, table in tables.items():
        area = io.metadata(table)["synthetic"]["area_m2"]
        first = int(np.count_nonzero(table.column("return_number").to_numpy() == 1))
        assert first / area == pytest.approx(cfg.density, rel=0.2), name


def test_als_returns_are_consistent_and_crowns_give_several(als):
    _, _, tables = als
    table = io.concat(list(tables.values()))
    rn = table.column("return_number").to_numpy()
    nr = table.column("number_of_returns").to_numpy()
    label = table.column("label").to_numpy()
    assert np.all((1 <= rn) & (rn <= nr))
    assert np.count_nonzero((label == 5) & (nr > 1)) > 0.3 * np.count_nonzero(label == 5)
    assert np.all(nr[label == 6] == 1) or np.mean(nr[label == 6] == 1) > 0.95


def test_als_roofs_dense_facades_sparse(als):
    # the point of ray casting: from the air roofs get many more points than walls
    _, _, tables = als
    label = io.concat(list(tables.values())).column("label").to_numpy()
    assert np.count_nonzero(label == 6) > 3 * np.count_nonzero(label == 64) > 0


# ----------------------------------------------------------------------------- MLS

@pytest.fixture(scope="module")
def mls(tmp_path_factory):
    cfg = MlsConfig(**SMALL_STREET)
    out = tmp_path_factory.mktemp("mls")
    files = generate_mls(cfg, 1, out)
    return cfg, files, [io.read(f) for f in files]


def test_mls_files_have_toronto_fields(mls):
    cfg, files, _ = mls
    assert [f.name for f in files] == [f"L{i:03d}.ply" for i in range(1, cfg.n_segments + 1)]
    expected = [("x", "f8"), ("y", "f8"), ("z", "f8"), ("red", "u1"), ("green", "u1"), ("blue", "u1"),
                ("scalar_Intensity", "f4"), ("scalar_GPSTime", "f4"), ("scalar_ScanAngleRank", "f4"),
                ("scalar_Label", "f4")]
    for f in files:
        ply = plyfile.PlyData.read(str(f))
        assert not ply.text and ply.byte_order == "<"
        vertex = ply["vertex"]
        assert [(p.name, np.dtype(p.dtype()).str[1:]) for p in vertex.properties] == expected
    # the same default field map as for the real Toronto-3D files reads the label
    table = io.read(files[0], fields={"label": "scalar_Label"})
    assert table.column("label").type == "int32"


def test_mls_every_class_and_colour_everywhere(mls):
    cfg, _, tables = mls
    for table in tables:  # every segment, not only their union
        present = set(np.unique(_mls_label(table)).tolist())
        assert present == set(MLS_CLASSES), set(MLS_CLASSES) - present
    table = io.concat(tables)
    rgb = np.column_stack([table.column(c).to_numpy() for c in ("red", "green", "blue")]).astype(float)
    label = _mls_label(table)
    intensity = table.column("intensity").to_numpy()
    assert np.all(intensity >= 0) and intensity.std() > 1
    # road markings: same surface as the road, different colour and intensity
    road, mark = label == 1, label == 2
    assert rgb[mark].mean() > rgb[road].mean() + 60
    assert intensity[mark].mean() > 2 * intensity[road].mean()
    z = table.column("z").to_numpy()
    assert abs(np.median(z[mark]) - np.median(z[road])) < 0.01


def test_mls_density_near_track(mls):
    # density = road + road-marking points within density_band (horizontal) of the track line,
    # per m² of that band
    cfg, _, tables = mls
    table = io.concat(tables)
    y = table.column("y").to_numpy() - cfg.origin[1]
    label = _mls_label(table)
    band = (np.abs(y - cfg.track_offset) <= cfg.density_band) & np.isin(label, [1, 2])
    density = np.count_nonzero(band) / (2 * cfg.density_band * cfg.length)
    assert density == pytest.approx(cfg.density, rel=0.2)
    # and it falls off with range: the far sidewalk is much sparser than the near road
    far = (np.abs(y - cfg.track_offset) > 8) & (label == 9)
    far_area = cfg.length * (cfg.sidewalk_width - 0.15 - max(0.0, 8 - (cfg.road_width / 2 - cfg.track_offset)))
    assert np.count_nonzero(far) / far_area < density / 3


def test_mls_segments_are_consecutive_stretches(mls):
    cfg, _, tables = mls
    edges = np.linspace(0, cfg.length, cfg.n_segments + 1) + cfg.origin[0]
    for table, lo, hi in zip(tables, edges[:-1], edges[1:]):
        x = table.column("x").to_numpy()
        assert lo <= x.min() and x.max() < hi
        assert np.all(np.diff(table.column("gps_time").to_numpy()) >= 0)


def test_default_street_is_demo_sized():
    scene = build_street_scene(MlsConfig(), 0)
    assert scene.mesh.n_triangles < 200_000
    from pcss.datasets.synthetic.mls import profile_plan

    plan = profile_plan(MlsConfig())
    rays = MlsConfig().length / plan["profile_spacing"] * plan["points_per_profile"]
    assert 200_000 < rays < 500_000  # hits are about 3/4 of the rays: 200-400k points


# ----------------------------------------------------------------------------- frames

@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    cfg = FramesConfig(n_frames=1)
    out = tmp_path_factory.mktemp("frames")
    files = generate_frames(cfg, 1, out, street=MlsConfig(**SMALL_STREET))
    return cfg, out, files


def test_frames_layout_and_counts(frames):
    cfg, out, files = frames
    for seq in ("00", "01"):
        scan = out / "sequences" / seq / "velodyne" / "000000.bin"
        labels = out / "sequences" / seq / "labels" / "000000.label"
        assert scan in files and labels in files
        assert (out / "sequences" / seq / "poses.txt") in files
        assert scan.stat().st_size // 16 == labels.stat().st_size // 4 > 50_000
        table = io.read(scan)
        assert table.num_rows == labels.stat().st_size // 4
        assert set(table.column_names) >= {"x", "y", "z", "intensity", "label", "instance"}
        remission = table.column("intensity").to_numpy()
        assert 0 <= remission.min() and remission.max() <= 1
        poses = np.loadtxt(out / "sequences" / seq / "poses.txt").reshape(-1, 3, 4)
        assert poses.shape[0] == cfg.n_frames and np.allclose(poses[0], np.eye(4)[:3])


def test_frames_beams_azimuths_and_ring_major_order(frames):
    cfg, out, _ = frames
    for scan in sorted(out.glob("sequences/*/velodyne/*.bin")):
        table = io.read(scan)
        x, y, z = (table.column(c).to_numpy() for c in "xyz")
        r = np.sqrt(x * x + y * y + z * z)
        elevation = np.degrees(np.arcsin(z / r))
        assert elevation.min() > cfg.fov_down - 0.15 and elevation.max() < cfg.fov_up + 0.15
        spacing = (cfg.fov_up - cfg.fov_down) / (cfg.beams - 1)
        beam = np.round((cfg.fov_up - elevation) / spacing).astype(int)
        assert np.all(np.abs(cfg.fov_up - beam * spacing - elevation) < 0.15)  # beams are sharp
        assert len(np.unique(beam)) == cfg.beams == 64
        assert np.all(np.diff(beam) >= 0), "ring-major order, top beam first"
        column = np.floor(0.5 * (-np.arctan2(y, x) / np.pi + 1) * cfg.azimuth_steps).astype(int)
        assert len(np.unique(column)) > 0.95 * cfg.azimuth_steps
        for ring in (0, 32, 63):
            cols = column[beam == ring]
            assert np.all(np.diff(cols) >= 0), "each ring sweeps the columns in order"


def test_frames_classes_are_the_mls_ids(frames):
    _, out, _ = frames
    present = set()
    for scan in out.glob("sequences/*/velodyne/*.bin"):
        present |= set(np.unique(io.read(scan).column("label").to_numpy()).tolist())
    # overhead wires hang above the +3 degree field of view everywhere in the street
    assert present == set(MLS_CLASSES) - {UTILITY_LINE}


# ----------------------------------------------------------------------------- config

@pytest.mark.parametrize("make, key", [
    (lambda: AlsConfig(density=0), "density"),
    (lambda: AlsConfig(building_height=(10, 5)), "building_height"),
    (lambda: MlsConfig(speed=-1), "speed"),
    (lambda: MlsConfig(track_offset=-4.5), "track_offset"),
    (lambda: FramesConfig(fov_down=5.0), "fov_down"),
    (lambda: FramesConfig(sequences="00"), "sequences"),
])
def test_bad_config_values_are_named(make, key):
    with pytest.raises(ConfigError, match=key):
        make()


def test_yaml_lists_become_tuples():
    cfg = AlsConfig(origin=[1.0, 2.0, 3.0], split_fractions=[2, 1, 1])
    assert cfg.origin == (1.0, 2.0, 3.0) and cfg.split_fractions == (2, 1, 1)
    assert dataclasses.replace(FramesConfig(), sequences=["00", "01"]).sequences == ("00", "01")
