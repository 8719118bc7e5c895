"""The ground model behind height_above_ground: analytic scenes, tiling, files."""

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss.errors import CloudFormatError, ConfigError
from pcss.features import compute_features
from pcss.features.ground import GroundModel, GroundSettings, fit_ground, fit_ground_tiles
from pcss.io import canonical


def _plane(x, y):
    return 0.1 * x + 0.05 * y + 100.0


BOXES = [(20, 20, 10, 8, 6.0), (60, 40, 5, 5, 3.0), (40, 55, 25, 12, 10.0)]   # x, y, w, d, height


def _scene(step=0.3, seed=0):
    """Points on a tilted plane (10 % in x, 5 % in y) with flat-roofed boxes standing on it, and
    each point's true height above the plane. Under a roof there is no ground in the data."""
    rng = np.random.default_rng(seed)
    x, y = (g.ravel() for g in np.meshgrid(np.arange(0, 100, step), np.arange(0, 80, step)))
    x = x + rng.uniform(-step / 3, step / 3, x.size)
    y = y + rng.uniform(-step / 3, step / 3, y.size)
    under = np.zeros(x.size, bool)
    for bx, by, w, d, _ in BOXES:
        under |= (x >= bx) & (x < bx + w) & (y >= by) & (y < by + d)
    parts = [np.column_stack([x[~under], y[~under], _plane(x[~under], y[~under])])]
    truth = [np.zeros(int((~under).sum()))]
    for bx, by, w, d, height in BOXES:
        rx, ry = (g.ravel() for g in np.meshgrid(np.arange(bx, bx + w, step), np.arange(by, by + d, step)))
        roof = _plane(bx, by) + height
        parts.append(np.column_stack([rx, ry, np.full(rx.size, roof)]))
        truth.append(roof - _plane(rx, ry))
    return np.concatenate(parts), np.concatenate(truth)


def test_heights_on_a_sloped_plane_with_boxes_within_5_cm():
    xyz, truth = _scene()
    model = fit_ground(xyz)
    error = np.abs(model.height_above(xyz) - truth)
    assert error.max() < 0.05, error.max()
    assert model.info["ground_cells"] < model.info["cells"]   # the roofs were found


def test_a_translated_copy_has_the_same_heights():
    xyz, _ = _scene()
    h = fit_ground(xyz).height_above(xyz)
    moved = xyz + [0.0, 0.0, 50.0]
    assert np.allclose(fit_ground(moved).height_above(moved), h, atol=1e-4)


def test_street_scene_cars_and_trees_are_objects():
    # mobile-mapping-like: ground seen everywhere except under parked cars (no points beneath)
    rng = np.random.default_rng(1)
    ground = np.column_stack([rng.uniform(0, 60, 40000), rng.uniform(0, 20, 40000)])
    cars = [(10, 5), (25, 5), (40, 12)]
    keep = np.ones(len(ground), bool)
    for cx, cy in cars:
        keep &= ~((abs(ground[:, 0] - cx) < 2.2) & (abs(ground[:, 1] - cy) < 1.0))
    g = np.column_stack([ground[keep], 0.02 * ground[keep, 0]])
    car_pts = []
    for cx, cy in cars:
        px, py = rng.uniform(cx - 2.2, cx + 2.2, 800), rng.uniform(cy - 1.0, cy + 1.0, 800)
        car_pts.append(np.column_stack([px, py, 0.02 * px + 1.5]))
    cars_xyz = np.concatenate(car_pts)
    model = fit_ground(np.concatenate([g, cars_xyz]))
    assert np.abs(model.height_above(g)).max() < 0.05
    assert np.allclose(model.height_above(cars_xyz), 1.5, atol=0.1)


def _write_tiles(tmp_path, xyz, offset, size=30.0, buffer=3.0):
    """Grid tiles with buffers, coordinates relative to ``offset``, as the tiling writes them."""
    local = xyz - offset
    paths = []
    for i, x0 in enumerate(np.arange(local[:, 0].min(), local[:, 0].max() + 1e-9, size)):
        inside = (local[:, 0] >= x0 - buffer) & (local[:, 0] < x0 + size + buffer)
        core = (local[inside, 0] >= x0) & (local[inside, 0] < x0 + size)
        table = pa.table({"x": local[inside, 0], "y": local[inside, 1], "z": local[inside, 2],
                          "core": core.astype(np.uint8)})
        table = canonical.with_metadata(table, {"offset": list(map(float, offset))})
        paths.append(tmp_path / f"t{i}.parquet")
        pq.write_table(table, paths[-1])
    return paths


def test_a_tiled_split_gives_the_untiled_clouds_model(tmp_path):
    xyz, _ = _scene(step=0.5)
    offset = np.array([1000.0, 2000.0, 90.0])
    xyz = xyz + offset
    tiles = _write_tiles(tmp_path, xyz, offset)
    assert len(tiles) > 2
    whole, tiled = fit_ground(xyz), fit_ground_tiles(tiles)
    assert whole.origin == tiled.origin
    assert np.array_equal(whole.z, tiled.z)


def test_height_above_ground_as_a_feature_column():
    xyz, truth = _scene(step=0.5)
    offset = np.array([500.0, 0.0, 20.0])
    model = fit_ground(xyz + offset)
    cols = compute_features(xyz, "r1", ["height_above_ground", "height"], offset=offset, ground=model)
    assert np.abs(cols["height_above_ground"] - truth).max() < 0.05
    assert np.allclose(cols["height"], xyz[:, 2] + 20.0)
    with pytest.raises(ValueError, match="ground model"):
        compute_features(xyz, "r1", ["height_above_ground"])


def test_model_file_round_trip_and_refusals(tmp_path):
    xyz, _ = _scene(step=0.6)
    model = fit_ground(xyz, GroundSettings(cell=2.0))
    path = model.save(tmp_path / "g.npz")
    back = GroundModel.load(path)
    assert back.origin == model.origin and back.cell == 2.0
    assert np.array_equal(back.z, model.z) and back.info == model.info
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not an archive")
    with pytest.raises(CloudFormatError, match="bad.npz"):
        GroundModel.load(bad)


@pytest.mark.parametrize("field", ["cell", "max_window", "slope", "dh0", "dh_max"])
def test_settings_must_be_positive(field):
    with pytest.raises(ConfigError, match=field):
        GroundSettings(**{field: 0.0})


def test_windows_grow_to_the_largest_building():
    windows = GroundSettings(cell=1.0, max_window=33.0).windows()
    assert [w for w, _ in windows] == [3, 5, 9, 17, 33]
    assert windows[0][1] == 0.25 and all(t <= 2.5 for _, t in windows)
