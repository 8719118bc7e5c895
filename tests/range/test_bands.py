"""Bands of range images (pcss.range.bands), frames (pcss.range.frames) and the feature stage's
no-return guard (pcss.features.tiles), on the real RELLIS-3D frame and small synthetic ones."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pytest

from pcss import io
from pcss.datasets.convert import convert_split
from pcss.datasets.registry import load_dataset
from pcss.errors import CloudFormatError, ConfigError
from pcss.features.tiles import NO_RETURN_COUNT, no_returns, tile_feature_table
from pcss.io.parquet import read_parquet, write_feature_parquet
from pcss.io.tiles import tile_paths
from pcss.range.bands import (BAND_SETS, BANDS, EIGEN_BANDS, BandStats, feature_columns, normalise,
                              point_bands, resolve_bands)
from pcss.range.frames import load_frame, make_frame, save_frame
from pcss.range.projection import GridProjection, SphericalProjection

SPEC = "m50-d0.5"


@pytest.fixture(scope="module")
def rellis(shared_data, tmp_path_factory):
    """The RELLIS-3D sample frame converted as the workflow does, and its m50-d0.5 features."""
    out = tmp_path_factory.mktemp("rellis")
    convert_split(load_dataset("rellis3d_sample"), "train", out / "tiles")
    (tile_path,) = tile_paths(out / "tiles")
    tile = read_parquet(tile_path)
    features = tile_feature_table(tile, SPEC, tile_file=tile_path)
    features_path = out / "features.parquet"
    write_feature_parquet(features, features_path)
    return tile_path, tile, features_path, features


# ----------------------------------------------------------------------------- names

def test_band_sets_are_the_thesis_three_and_ten_bands():
    assert resolve_bands("xyz") == ["x", "y", "z"]
    assert len(resolve_bands("features")) == 10 and resolve_bands("features")[3:] == list(EIGEN_BANDS)
    assert resolve_bands(None) == list(BANDS) and len(BANDS) == 13
    assert resolve_bands(["z", "scattering"]) == ["z", "sphericity"]
    assert set(BAND_SETS) == {"xyz", "features"}
    with pytest.raises(ConfigError, match="unknown band"):
        resolve_bands(["x", "curvature"])
    with pytest.raises(ConfigError, match="band set"):
        resolve_bands("rgb")
    assert feature_columns(["x", "planarity", "normal_angle"], SPEC) == {
        "planarity": "planarity_m50", "normal_angle": "verticality_m50"}
    assert feature_columns(["linearity"], "k100") == {"linearity": "linearity_k100"}


# ----------------------------------------------------------------------------- the real frame

def test_point_bands_of_the_real_frame_and_its_features(rellis):
    _, tile, _, features = rellis
    values = point_bands(tile, features, BANDS, SPEC)
    assert values.shape == (131_072, 13) and values.dtype == np.float32
    col = {n: values[:, j] for j, n in enumerate(BANDS)}
    xyz = np.column_stack([tile.column(c).to_numpy() for c in "xyz"])
    np.testing.assert_allclose(col["range"], np.linalg.norm(xyz, axis=1), rtol=1e-6)
    assert np.array_equal(col["intensity"], tile.column("intensity").to_numpy())
    for name in EIGEN_BANDS:
        assert np.array_equal(col[name], features.column(f"{name}_m50").to_numpy(), equal_nan=True), name
    vert = features.column("verticality_m50").to_numpy()
    np.testing.assert_allclose(col["normal_angle"], np.degrees(np.arccos(1 - vert.astype(np.float64))), atol=1e-4)
    zero = no_returns(tile)
    assert zero.sum() == 53_364
    assert np.isnan(values[zero, 5:]).all() and not np.isnan(values[~zero]).any()
    angle = col["normal_angle"][~zero]
    assert 0 <= angle.min() and angle.max() <= 90
    # ground (the lowest rings, near the sensor) is flat, trees are not
    assert np.median(angle[(xyz[~zero, 2] < -0.5) & (np.linalg.norm(xyz[~zero, :2], axis=1) < 8)]) < 15
    with pytest.raises(ConfigError, match="feature table"):
        point_bands(tile, None, "features", SPEC)


@pytest.mark.parametrize("projection", [SphericalProjection(64, 1024, 22.5, -22.5), GridProjection(64, 2048, 512)],
                         ids=["angles", "sensor"])
def test_a_frame_holds_the_winners_bands_and_classes(rellis, projection):
    tile_path, tile, features_path, features = rellis
    frame = make_frame(tile_path, features_path, projection, SPEC)
    assert frame.band_names == tuple(BANDS) and frame.bands.shape == (13, 64, projection.width)
    assert frame.frame == "000104" and frame.class_names[0] == "grass"
    values = point_bands(tile, features, BANDS, SPEC)
    mask = frame.mask
    winners = frame.winner[mask]
    assert np.array_equal(frame.bands[:, mask], values[winners].T, equal_nan=True)
    assert np.all(frame.bands[:, ~mask] == 0) and np.all(frame.labels[~mask] == -1)
    cls = tile.column("class").to_numpy()
    assert np.array_equal(frame.labels[mask], cls[winners])
    assert np.array_equal(frame.point_class, cls)
    has = frame.rows >= 0
    assert has.sum() == 131_072 - 53_364
    back = frame.pixel_map.back_project(frame.labels)
    assert np.array_equal(back[winners], cls[winners]) and np.all(back[~has] == -1)
    assert np.array_equal(frame.range_image[mask], frame.point_range[winners])


def test_a_frame_refuses_a_feature_table_of_another_spec_or_tile(rellis, tmp_path):
    tile_path, tile, features_path, features = rellis
    with pytest.raises(CloudFormatError, match="computed for neighbourhood m50-d0.5, not m30-d0.5"):
        make_frame(tile_path, features_path, SphericalProjection(64, 512, 22.5, -22.5), "m30-d0.5")
    other = tmp_path / "other.parquet"
    io.write(io.update_metadata(tile.slice(0, 1000)), other)
    with pytest.raises(CloudFormatError, match="computed for tile 000104.parquet, not other.parquet"):
        make_frame(other, features_path, SphericalProjection(64, 512, 22.5, -22.5), SPEC)
    with pytest.raises(CloudFormatError, match="ring and column"):
        make_frame(tile.drop_columns(["ring", "column"]), None, GridProjection(64, 2048, 512))


def test_frame_save_load_round_trip(rellis, tmp_path):
    tile_path, _, features_path, _ = rellis
    frame = make_frame(tile_path, features_path, GridProjection(64, 2048, 1024), SPEC)
    path = save_frame(tmp_path / "f.npz", frame)
    back = load_frame(path)
    for name in ("bands", "labels", "winner", "rows", "cols", "point_class", "point_range", "xyz"):
        a, b = getattr(frame, name), getattr(back, name)
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True), name
    assert (back.band_names, back.projection, back.frame, back.class_names) == \
        (frame.band_names, frame.projection, frame.frame, frame.class_names)
    assert np.array_equal(back.pixel_map.pixel(), frame.pixel_map.pixel())
    assert [p.name for p in tmp_path.iterdir()] == ["f.npz"]         # no temporary left behind


def _small_frame():
    rng = np.random.default_rng(0)
    xyz = rng.normal(size=(400, 3)) * [10, 10, 1]
    tile = io.make_table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                          "intensity": rng.random(400).astype(np.float32),
                          "class": rng.integers(-1, 4, 400).astype(np.int32)}, {"tile": {"id": "t"}})
    return make_frame(tile, None, SphericalProjection(16, 64))


def test_corrupt_or_foreign_npz_is_an_error_naming_the_file(tmp_path):
    frame = _small_frame()
    assert frame.band_names == ("x", "y", "z", "range", "intensity")
    good = save_frame(tmp_path / "good.npz", frame)
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file at all")
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, meta=np.array(json.dumps({"format": "something"})), bands=np.zeros(3))
    partial = tmp_path / "partial.npz"
    np.savez(partial, meta=np.array(json.dumps({"format": "pcss-range-frame", "version": 1})))
    for path in (cut, junk, foreign, partial, tmp_path / "absent.npz"):
        with pytest.raises(CloudFormatError) as err:
            load_frame(path)
        assert str(path) in str(err.value)


# ----------------------------------------------------------------------------- statistics

def _images(rng, n=3):
    images, masks = [], []
    for i in range(n):
        img = rng.normal(i, 1 + i, size=(4, 8, 16)).astype(np.float32)
        img[2, rng.random((8, 16)) < 0.3] = np.nan                  # an undefined feature
        img[3] = 5.0                                                 # a constant band
        images.append(img)
        masks.append(rng.random((8, 16)) < 0.7)
    return images, masks


def test_band_stats_merged_equal_all_at_once():
    images, masks = _images(np.random.default_rng(3))
    names = ["a", "b", "c", "d"]
    merged = BandStats.merge([BandStats.of_image(i, m, names) for i, m in zip(images, masks)])
    streamed = BandStats.accumulate(images, masks, names)
    reverse = BandStats.merge([BandStats.of_image(i, m, names) for i, m in zip(images[::-1], masks[::-1])])
    values = np.concatenate([img[:, m] for img, m in zip(images, masks)], axis=1).astype(np.float64)
    for stats in (merged, streamed, reverse):
        assert stats.count.tolist() == np.isfinite(values).sum(1).tolist()
        np.testing.assert_allclose(stats.mean, np.nanmean(values, axis=1), rtol=1e-10)
        np.testing.assert_allclose(stats.std, np.nanstd(values, axis=1), rtol=1e-9, atol=1e-12)
    back = BandStats.from_dict(json.loads(json.dumps(merged.to_dict())))
    assert back.names == merged.names and np.array_equal(back.count, merged.count)
    np.testing.assert_allclose(back.std, merged.std)
    assert merged.select(["c", "a"]).names == ("c", "a")
    empty = BandStats.of_image(images[0], np.zeros((8, 16), bool), names)
    assert empty.count.sum() == 0 and np.isnan(empty.mean).all()
    np.testing.assert_allclose(BandStats.merge([empty, merged]).mean, merged.mean)


def test_normalise_standardises_zeroes_nan_and_empty_and_appends_the_mask():
    images, masks = _images(np.random.default_rng(4), n=1)
    image, mask = images[0], masks[0]
    stats = BandStats.of_image(image, mask, list("abcd"))
    out = normalise(image, mask, stats)
    assert out.shape == (5, 8, 16) and out.dtype == np.float32
    assert np.array_equal(out[-1], mask.astype(np.float32))
    assert np.all(out[:-1, ~mask] == 0) and np.isfinite(out).all()
    defined = mask & np.isfinite(image[2])
    assert np.all(out[2][mask & ~defined] == 0)
    for b in range(3):
        sel = mask & np.isfinite(image[b])
        assert abs(out[b][sel].mean()) < 1e-5 and abs(out[b][sel].std() - 1) < 1e-4
    assert np.all(out[3][mask] == 0)                                  # zero spread: divided by 1
    np.testing.assert_array_equal(normalise(image, mask, "frame"), out)
    other = BandStats.of_image(image * 2 + 1, mask, list("abcd"))
    assert not np.allclose(normalise(image, mask, other), out)
    np.testing.assert_array_equal(normalise(image[[2, 0]], mask, stats, names=["c", "a"]), out[[2, 0, 4]])


# ----------------------------------------------------------------------------- the no-return guard

def test_no_returns_are_left_out_of_the_feature_stage(rellis):
    _, tile, _, features = rellis
    zero = no_returns(tile)
    counts = features.column("neighbours_m50").to_numpy()
    assert np.all(counts[zero] == NO_RETURN_COUNT) and counts[~zero].min() >= 1
    for name in features.column_names:
        if not name.startswith("neighbours"):
            assert np.isnan(features.column(name).to_numpy()[zero]).all(), name
    alone = tile_feature_table(tile.filter(pa.array(~zero)), SPEC)
    for name in features.column_names:
        assert np.array_equal(features.column(name).to_numpy()[~zero], alone.column(name).to_numpy(),
                              equal_nan=True), name
    meta = io.metadata(features)
    assert meta["no_return_points"] == 53_364 and meta["source_points"] == 131_072


def test_zero_points_of_other_tiles_are_points(tmp_path):
    rng = np.random.default_rng(5)
    xyz = np.vstack([rng.uniform(-1, 1, (300, 3)), np.zeros((3, 3))])
    cloud = io.make_table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]})
    assert not no_returns(cloud).any()
    table = tile_feature_table(cloud, "r0.5")
    assert np.all(table.column("neighbours_r0.5").to_numpy()[-3:] > 3)
    frame = io.update_metadata(cloud, tile={"id": "f", "mode": "frames"})
    steps = []
    guarded = tile_feature_table(frame, "r0.5", progress=steps.append)
    assert np.all(guarded.column("neighbours_r0.5").to_numpy()[-3:] == NO_RETURN_COUNT)
    assert sum(steps) == 303                                           # every core point counted
    only = io.update_metadata(io.make_table({"x": np.zeros(4), "y": np.zeros(4), "z": np.zeros(4)}),
                              tile={"id": "g", "mode": "frames"})
    empty = tile_feature_table(only, "r0.5")
    assert empty.num_rows == 4 and np.isnan(empty.column("planarity_r0.5").to_numpy()).all()
    assert empty.column_names == guarded.column_names
