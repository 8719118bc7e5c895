"""Spherical and sensor-grid projection (pcss.range.projection): every point's pixel, the nearest
point winning a pixel, masks, back-projection; the real RELLIS-3D and SemanticKITTI frames; the
registry's field of view."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import yaml

from pcss.datasets.registry import load_dataset
from pcss.errors import ConfigError
from pcss.io.kitti import read_kitti
from pcss.range.projection import (GridProjection, PixelMap, SphericalProjection, projection_for,
                                   projection_from_dict)

RELLIS_GRID = {"rings": 64, "columns": 2048, "order": "column_major"}


def direction(yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Unit vectors of the RangeNet++ angles: yaw = -atan2(y, x), pitch = asin(z)."""
    return np.column_stack([np.cos(pitch) * np.cos(-yaw), np.cos(pitch) * np.sin(-yaw), np.sin(pitch)])


def xyz_of(table) -> np.ndarray:
    return np.column_stack([table.column(c).to_numpy() for c in "xyz"])


# ----------------------------------------------------------------------------- the angles

def test_a_point_at_known_angles_lands_in_the_pixel_they_give():
    proj = SphericalProjection(64, 1024, 3.0, -25.0)
    rows, cols = np.meshgrid(np.arange(64), np.arange(0, 1024, 7), indexing="ij")
    rows, cols = rows.ravel(), cols.ravel()
    fov = np.radians(28.0)
    pitch = np.radians(-25.0) + (1.0 - (rows + 0.5) / 64) * fov       # the pixel's centre
    yaw = ((cols + 0.5) / 1024 * 2.0 - 1.0) * np.pi
    ranges = np.linspace(1.0, 80.0, rows.size)
    pm = proj.project(direction(yaw, pitch) * ranges[:, None])
    assert np.array_equal(pm.rows, rows) and np.array_equal(pm.cols, cols)


def test_the_axes_and_the_clipping():
    proj = SphericalProjection(64, 1024, 3.0, -25.0)
    pm = proj.project(np.array([[10.0, 0, 0], [0, 10.0, 0], [-10.0, 0, 0], [0, -10.0, 0],
                                [10.0, 0, 5.0], [10.0, 0, -20.0]]))
    # forward: yaw 0 -> the middle column; pitch 0 -> row floor((1 - 25/28) 64) = 6
    assert (pm.rows[0], pm.cols[0]) == (6, 512)
    assert pm.cols[1] == 256 and pm.cols[2] == 0 and pm.cols[3] == 768   # left, back, right
    assert pm.rows[4] == 0 and pm.rows[5] == 63                          # above / below the fov


def test_zero_range_and_non_finite_points_get_no_pixel_and_no_warning():
    xyz = np.array([[0.0, 0, 0], [np.nan, 1, 1], [np.inf, 0, 0], [5.0, 1, 0], [0, 0, 0]])
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        pm = SphericalProjection(64, 512).project(xyz)
        grid = GridProjection(64, 2048, 512).project(xyz, np.arange(5), np.arange(5) * 100)
    for m in (pm, grid):
        assert m.rows.tolist()[:3] == [-1, -1, -1] and m.rows[4] == -1 and m.rows[3] >= 0
        assert np.array_equal(m.rows < 0, m.cols < 0)
        assert m.mask().sum() == 1 and m.winner[m.rows[3], m.cols[3]] == 3
        assert m.pixel()[0] == -1 and m.projected().tolist() == [False, False, False, True, False]


# ----------------------------------------------------------------------------- winners

def test_the_nearest_point_wins_a_shared_pixel_and_every_point_keeps_it():
    d = direction(np.array([0.3]), np.array([-0.1]))[0]
    xyz = np.array([d * 5.0, d * 2.0, d * 9.0, -d * 4.0])
    pm = SphericalProjection(64, 1024).project(xyz)
    assert len({(r, c) for r, c in zip(pm.rows[:3], pm.cols[:3])}) == 1   # one pixel
    assert pm.winner[pm.rows[0], pm.cols[0]] == 1                          # the 2 m point
    assert pm.is_winner().tolist() == [False, True, False, True]
    assert pm.mask().sum() == 2


def test_winners_are_the_nearest_of_each_pixel_on_a_random_frame():
    rng = np.random.default_rng(0)
    xyz = rng.normal(size=(20_000, 3)) * [20, 20, 2]
    pm = SphericalProjection(32, 256).project(xyz)
    r = np.linalg.norm(xyz, axis=1)
    nearest = np.full(32 * 256, np.inf)
    np.minimum.at(nearest, pm.pixel(), r)
    full = pm.winner.ravel() >= 0
    assert np.array_equal(full, np.isfinite(nearest))
    assert np.array_equal(r[pm.winner.ravel()[full]], nearest[full])
    assert np.array_equal(pm.mask().ravel(), np.bincount(pm.pixel(), minlength=32 * 256) > 0)


def test_point_0_alone_in_its_pixel_is_kept():
    xyz = np.array([[10.0, 0, 0], [0, 10.0, 0], [0, 10.0, 0.001]])   # point 0 alone
    pm = SphericalProjection(64, 1024).project(xyz)
    assert pm.winner[pm.rows[0], pm.cols[0]] == 0 and pm.mask()[pm.rows[0], pm.cols[0]]
    image = pm.image(np.array([7, 8, 9]), fill=-5)
    assert image[pm.rows[0], pm.cols[0]] == 7
    assert pm.mask().sum() == 2 and (image == -5).sum() == 64 * 1024 - 2


def test_empty_pixels_are_masked_and_filled():
    rng = np.random.default_rng(1)
    xyz = rng.normal(size=(500, 3)) * [10, 10, 1]
    pm = SphericalProjection(64, 512).project(xyz)
    values = rng.normal(size=(500, 3)).astype(np.float32)
    image = pm.image(values, fill=np.nan)
    assert image.shape == (3, 64, 512) and image.dtype == np.float32
    assert np.array_equal(np.isnan(image[0]), ~pm.mask())
    w = pm.winner[pm.mask()]
    assert np.array_equal(image[:, pm.mask()], values[w].T)


def test_back_projection_gives_every_point_its_pixels_label():
    rng = np.random.default_rng(2)
    xyz = np.vstack([rng.normal(size=(3000, 3)) * [10, 10, 1], np.zeros((5, 3))])
    pm = SphericalProjection(16, 128).project(xyz)
    labels = rng.integers(0, 6, size=(16, 128)).astype(np.int16)
    per_point = pm.back_project(labels)
    has = pm.projected()
    assert per_point.dtype == np.int16 and not has[-5:].any()
    assert np.array_equal(per_point[has], labels[pm.rows[has], pm.cols[has]])
    assert np.all(per_point[~has] == -1)
    stack = pm.back_project(np.stack([labels, labels * 2]))
    assert stack.shape == (3005, 2) and np.array_equal(stack[has, 1], 2 * per_point[has])
    assert pm.back_project(labels.astype(np.uint8)).min() == -1          # widened for the fill


def test_pixel_map_from_pixels_and_dicts_round_trip():
    for proj in (SphericalProjection(64, 2048, 22.5, -22.5), GridProjection(64, 2048, 512)):
        assert projection_from_dict(proj.to_dict()) == proj
        assert type(proj).from_dict(proj.to_dict()) == proj
    with pytest.raises(ConfigError, match="fov_down"):
        SphericalProjection(64, 1024, -5.0, 3.0)
    with pytest.raises(ConfigError, match="width"):
        SphericalProjection(64, 0)
    pm = PixelMap.from_pixels(np.array([0, 0, -1]), np.array([1, 1, -1]), np.array([3.0, 2.0, 0.0]), 2, 2)
    assert pm.winner.tolist() == [[-1, 1], [-1, -1]]


# ----------------------------------------------------------------------------- real frames

@pytest.fixture(scope="module")
def rellis(shared_data):
    return read_kitti(shared_data / "scans" / "rellis3d" / "000104.bin", grid=RELLIS_GRID)


@pytest.fixture(scope="module")
def kitti(shared_data):
    return read_kitti(shared_data / "scans" / "semantickitti" / "00" / "velodyne" / "000000.bin")


def test_rellis_sensor_grid_rows_are_rings_and_spherical_rows_agree(rellis):
    xyz = xyz_of(rellis)
    ring, column = rellis.column("ring").to_numpy(), rellis.column("column").to_numpy()
    zero = np.all(xyz == 0, axis=1)
    assert zero.sum() == 53_364
    for width in (512, 1024, 2048):
        grid = GridProjection(64, 2048, width).project(xyz, ring, column)
        assert np.array_equal(grid.rows[~zero], ring[~zero])
        assert np.array_equal(grid.cols[~zero], column[~zero] * width // 2048)
        assert np.all(grid.rows[zero] == -1) and np.all(grid.cols[zero] == -1)
    assert grid.is_winner()[~zero].all()                  # at the native width no pixel is shared
    # Spherical rows at the registry's +-22.5 deg (SalsaNext): each ring one row, in ring order,
    # but 64 rings over 33.4 deg fill only part of 64 rows of 0.70 deg.
    sph = SphericalProjection(64, 2048, 22.5, -22.5).project(xyz)
    nz = ~zero
    span = [np.ptp(sph.rows[nz][ring[nz] == i]) for i in range(64)]
    first = np.array([sph.rows[nz][ring[nz] == i].min() for i in range(64)])
    used = np.unique(sph.rows[nz]).size
    diff = sph.rows[nz] - ring[nz]
    print(f"\nRELLIS 000104, spherical +-22.5 deg vs ring: row - ring {diff.min()}..{diff.max()}, "
          f"|row - ring| <= 1 for {np.mean(np.abs(diff) <= 1):.3f} of the points; {used} of 64 rows used")
    assert max(span) == 0 and np.all(np.diff(first) >= 0) and used < 64
    # With the measured elevation span (half a ring spacing beyond the outer rings) row = ring.
    elevation = np.degrees(np.arcsin(xyz[nz, 2] / np.linalg.norm(xyz[nz], axis=1)))
    per_ring = np.array([np.median(elevation[ring[nz] == i]) for i in range(64)])
    half = 0.5 * np.mean(-np.diff(per_ring))
    fitted = SphericalProjection(64, 2048, per_ring[0] + half, per_ring[-1] - half).project(xyz)
    agree = np.mean(fitted.rows[nz] == ring[nz])
    print(f"RELLIS 000104, spherical fov {per_ring[0] + half:+.2f}/{per_ring[-1] - half:+.2f} deg: "
          f"row = ring for {agree:.4f} of the points")
    assert agree > 0.99


def test_semantickitti_winner_fractions_at_the_three_widths(kitti, rellis):
    fractions = {}
    for name, table, fov in (("SemanticKITTI 00/000000", kitti, (3.0, -25.0)),
                             ("RELLIS 000104", rellis, (22.5, -22.5))):
        xyz = xyz_of(table)
        for width in (512, 1024, 2048):
            pm = SphericalProjection(64, width, *fov).project(xyz)
            has = pm.projected()
            fractions[name, width] = frac = pm.is_winner()[has].mean()
            print(f"\n{name} 64 x {width}: {frac:.3f} of the projected points win their pixel, "
                  f"{pm.mask().mean():.3f} of the pixels filled", end="")
    k = [fractions["SemanticKITTI 00/000000", w] for w in (512, 1024, 2048)]
    assert k[0] < 0.3 < 0.6 < k[2] and k[0] < k[1] < k[2]     # at 512 most points share a pixel
    r = [fractions["RELLIS 000104", w] for w in (512, 1024, 2048)]
    assert r[0] < r[1] < r[2]


def test_a_40_line_sensor_in_64_rows_leaves_a_third_of_the_rows_empty():
    """SemanticPOSS (Hesai Pandora, 40 lines, +7/-16 deg) in the thesis's 64-row images,
    on synthetic 40-beam frames of the street scene."""
    from pcss.datasets.synthetic import mesh as M
    from pcss.datasets.synthetic.frames import FramesConfig, beam_elevations, scan_frame
    from pcss.datasets.synthetic.mls import MlsConfig, build_street_scene

    cfg = FramesConfig(beams=40, fov_up=7.0, fov_down=-16.0, azimuth_steps=1800)
    street = MlsConfig()
    scene = build_street_scene(street, 0)
    caster = M.Raycaster(scene.mesh)
    rng = np.random.default_rng(1)
    elevations = beam_elevations(cfg, rng)
    fov = load_dataset("semanticposs").projection
    empty = []
    for x in (4.0, 12.0, 20.0):
        f = scan_frame(scene, caster, cfg, elevations, np.array([x, street.track_offset, cfg.sensor_height]),
                       0.0, rng)
        pm = SphericalProjection(64, 1024, fov["fov_up"], fov["fov_down"]).project(f["xyz"])
        empty.append(1.0 - np.unique(pm.rows[pm.rows >= 0]).size / 64)
    print(f"\n40 beams in 64 rows over +7/-16 deg: {np.round(empty, 3).tolist()} of the rows empty")
    assert all(0.3 < e < 0.42 for e in empty)


# ----------------------------------------------------------------------------- the registry

def test_projection_for_picks_the_grid_or_the_fov():
    rellis = load_dataset("rellis3d_sample")
    assert projection_for(rellis, 512, pixel_grid="sensor") == GridProjection(64, 2048, 512)
    assert projection_for(rellis, 1024, pixel_grid="angles") == SphericalProjection(64, 1024, 22.5, -22.5)
    kitti = load_dataset("semantickitti_sample")
    assert projection_for(kitti, 2048, pixel_grid="sensor") == SphericalProjection(64, 2048, 3.0, -25.0)
    assert projection_for(load_dataset("semanticposs"), 1024) == SphericalProjection(64, 1024, 7.0, -16.0)
    assert projection_for(load_dataset("synthetic_frames"), 512) == SphericalProjection(64, 512, 3.0, -25.0)
    assert load_dataset("rellis3d").projection == {"fov_up": 22.5, "fov_down": -22.5}
    with pytest.raises(ConfigError, match="no projection field of view"):
        projection_for(load_dataset("autzen"), 512)
    with pytest.raises(ConfigError, match="rings"):
        projection_for(rellis, 512, height=32, pixel_grid="sensor")
    with pytest.raises(ConfigError, match="pixel_grid"):
        projection_for(rellis, 512, pixel_grid="spherical")


def _user_entry(tmp_path, name: str, **changes):
    from pcss.datasets.registry import entry_path

    doc = yaml.safe_load(entry_path(name).read_text())
    doc.update(changes)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_the_registry_checks_the_field_of_view(tmp_path):
    with pytest.raises(ConfigError, match="fov_down .* must be below fov_up"):
        load_dataset(_user_entry(tmp_path, "synthetic_frames", projection={"fov_up": -3, "fov_down": 2}))
    with pytest.raises(ConfigError, match="projection"):
        load_dataset(_user_entry(tmp_path, "synthetic_frames", projection={"fov_up": 3}))
    with pytest.raises(ConfigError, match="scans"):     # a field of view on airborne data
        load_dataset(_user_entry(tmp_path, "autzen", projection={"fov_up": 3, "fov_down": -25}))
