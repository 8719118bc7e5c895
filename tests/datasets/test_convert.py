"""Registry → converted tiles: class maps, regions, units, offsets; on the real Autzen sample too."""

import numpy as np
import pyarrow.parquet as pq
import pytest

from pcss import io
from pcss.datasets.convert import apply_class_map, convert_split, region_mask
from pcss.datasets.registry import ClassMap, expand, load_dataset
from pcss.datasets.tiling import stitch
from pcss.io.tiles import tile_paths
from pcss.errors import ConfigError


def test_class_map_sends_unlisted_ids_to_ignore():
    cmap = ClassMap("three", ("building", "vegetation", "ground"), {6: 0, 5: 1, 2: 2}, ignore=-1)
    labels = np.array([6, 5, 2, 1, 0, 200, -4])
    assert apply_class_map(labels, cmap).tolist() == [0, 1, 2, -1, -1, -1, -1]


def test_region_is_half_open():
    table = io.make_table({"x": [0.0, 1.0, 2.0], "y": [0.0, 0.0, 5.0], "z": [0.0, 0.0, 0.0]})
    assert region_mask(table, {"xmin": 1.0, "xmax": 2.0}).tolist() == [False, True, False]
    assert region_mask(table, {"ymin": 5.0}).tolist() == [False, False, True]


def test_expand_uses_defaults_and_environment():
    assert expand("${NOPE_UNSET:-a/b}/c", env={}) == "a/b/c"
    assert expand("${X}/raw", env={"X": "/data"}) == "/data/raw"
    with pytest.raises(ConfigError, match="NOPE_UNSET"):
        expand("${NOPE_UNSET}", env={})


def test_unknown_dataset_is_named():
    with pytest.raises(ConfigError, match="no_such_dataset"):
        load_dataset("no_such_dataset")


def test_autzen_converts_to_metres_with_three_classes(shared_data, tmp_path):
    ds = load_dataset("autzen")
    raw = io.read(ds.split_files("train")[0])
    totals = {}
    for split in ds.splits:
        manifest = convert_split(ds, split, tmp_path / split)
        tiles = tile_paths(tmp_path / split)
        cloud = stitch(tiles)
        meta = io.metadata(pq.read_table(tiles[0]))
        assert meta["unit"] == "m" and meta["native_unit"] == "foot"
        assert meta["class_names"] == ["building", "vegetation", "ground"]
        classes = cloud.column("class").to_numpy()
        labels = cloud.column("label").to_numpy()
        assert set(np.unique(classes[labels == 1])) == {-1}      # unclassified is ignored, kept
        assert {0, 1, 2} <= set(np.unique(classes))               # all three classes in every split
        totals[split] = cloud.num_rows
        assert manifest["points"] == cloud.num_rows
    assert sum(totals.values()) == raw.num_rows == 110_000
    # Feet → metres: the converted extent is the native extent × 0.3048.
    x_native = raw.column("x").to_numpy()
    span_native = x_native.max() - x_native.min()
    xs = np.concatenate([stitch(tile_paths(tmp_path / s)).column("x").to_numpy() for s in ds.splits])
    assert xs.max() - xs.min() == pytest.approx(span_native * 0.3048, rel=1e-9)
