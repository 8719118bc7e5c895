"""The completeness record of a feature table: written with the data by ``tile_feature_table``,
checked against the tile by every reader (``read_tile_points``, the manifest writer and reader).
A table for another tile, a table cut short, a tile converted again after its table, and a table
without a record are each refused, naming the table and the tile and saying what to do."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss.errors import CloudFormatError
from pcss.features.reader import read_tile_points
from pcss.features.sets import (RECORD, read_feature_manifest, tile_fingerprint, with_record,
                                write_feature_manifest)
from pcss.features.tiles import tile_feature_table
from pcss.io import canonical
from pcss.io.parquet import write_feature_parquet, write_parquet
from pcss.io.tiles import MANIFEST

SPEC = "r1"
COLUMNS = ["planarity_r1"]


def _tile(seed: int, n: int = 400) -> pa.Table:
    rng = np.random.default_rng(seed)
    xyz = rng.uniform(0, [6, 6, 1], size=(n, 3))
    core = (xyz[:, 0] < 5).astype(np.uint8)
    return canonical.make_table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                                 "class": rng.integers(0, 3, n), "point_index": np.arange(n) + 1000 * seed,
                                 "core": core})


@pytest.fixture
def split(tmp_path):
    """Two tiles (a tiled folder with its manifest) and their feature tables, as the workflow
    writes them."""
    tiles, feats = tmp_path / "tiles", tmp_path / "features"
    entries = []
    for i, name in enumerate(("0_0", "1_0")):
        tile = _tile(i)
        write_parquet(tile, tiles / f"{name}.parquet")
        write_feature_parquet(tile_feature_table(tile, SPEC, ["planarity"], tile_file=tiles / f"{name}.parquet"),
                              feats / f"{name}.parquet")
        entries.append({"file": f"{name}.parquet"})
    (tiles / MANIFEST).write_text(json.dumps({"tiles": entries}))
    return tiles, feats


def _pair(split, name="0_0"):
    tiles, feats = split
    return feats / f"{name}.parquet", tiles / f"{name}.parquet"


def test_the_record_names_the_tile_the_spec_and_the_features(split):
    feats, tile = _pair(split)
    record = canonical.metadata(pq.read_table(feats))[RECORD]
    assert record["complete"] is True and record["spec"] == SPEC
    assert record["tile"] == {"file": "0_0.parquet", "rows": 400, "fingerprint": tile_fingerprint(pq.read_table(tile))}
    assert record["features"] == ["planarity"] and "planarity_r1" in record["columns"]


def test_the_fingerprint_tells_tiles_apart_and_ignores_other_columns():
    a, b = _tile(0), _tile(1)
    assert tile_fingerprint(a) != tile_fingerprint(b)
    assert tile_fingerprint(a) == tile_fingerprint(a.drop_columns(["class", "core"]))
    moved = a.set_column(0, "x", pa.array(a.column("x").to_numpy() + 1e-9))
    assert tile_fingerprint(moved) != tile_fingerprint(a)


def test_a_consistent_pair_is_read_and_listed(split, tmp_path):
    feats, tile = _pair(split)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        points = read_tile_points(feats, tile, COLUMNS)
    assert len(points) == int(pq.read_table(tile).column("core").to_numpy().sum())
    manifest = write_feature_manifest(split[0], sorted(split[1].glob("*.parquet")), tmp_path / "m.json", spec=SPEC)
    assert len(manifest["tiles"]) == 2
    assert read_feature_manifest(tmp_path / "m.json")[0] == [str(split[1] / "0_0.parquet"),
                                                             str(split[1] / "1_0.parquet")]


def _everywhere(split, tmp_path, match):
    """Each reader refuses the pair 0_0, naming the table and the tile and saying what to do."""
    feats, tile = _pair(split)
    for read in (lambda: read_tile_points(feats, tile, COLUMNS),
                 lambda: write_feature_manifest(split[0], sorted(split[1].glob("*.parquet")),
                                                tmp_path / "m.json", spec=SPEC)):
        with pytest.raises(CloudFormatError, match=match) as caught:
            read()
        assert caught.value.path == str(feats)
        assert str(tile) in str(caught.value) and "delete the feature table and rerun" in str(caught.value)
    assert not (tmp_path / "m.json").exists()


def test_a_table_computed_for_another_tile_is_refused(split, tmp_path):
    feats, tile = _pair(split)
    other, _ = _pair(split, "1_0")
    feats.write_bytes(other.read_bytes())
    _everywhere(split, tmp_path, "computed for tile 1_0.parquet, not 0_0.parquet")


def test_a_table_for_another_tile_of_the_same_name_and_size_is_refused(split, tmp_path):
    feats, tile = _pair(split)
    write_parquet(_tile(7), tile)          # the tile converted again, from other points
    _everywhere(split, tmp_path, "computed from other points")


def test_a_table_with_fewer_rows_is_refused(split, tmp_path):
    feats, tile = _pair(split)
    table = pq.read_table(feats)
    write_feature_parquet(canonical.with_metadata(table.slice(0, 300), canonical.metadata(table)), feats)
    _everywhere(split, tmp_path, "it has 300 rows, the tile 400")


def test_a_table_not_marked_complete_is_refused(split, tmp_path):
    feats, tile = _pair(split)
    table = pq.read_table(feats)
    record = {**canonical.metadata(table)[RECORD], "complete": False}
    write_feature_parquet(with_record(table, record), feats)
    _everywhere(split, tmp_path, "does not say complete")


def test_a_table_for_another_spec_stops_the_manifest(split, tmp_path):
    with pytest.raises(CloudFormatError, match="computed for neighbourhood r1, not r2"):
        write_feature_manifest(split[0], sorted(split[1].glob("*.parquet")), tmp_path / "m.json", spec="r2")


def test_a_table_without_a_record_is_refused_by_the_manifests(split, tmp_path):
    write_feature_manifest(split[0], sorted(split[1].glob("*.parquet")), tmp_path / "old.json", spec=SPEC)
    feats, tile = _pair(split)
    table = pq.read_table(feats)
    old = {k: v for k, v in canonical.metadata(table).items() if k != RECORD}
    write_feature_parquet(canonical.with_metadata(table, old), feats)     # as written before records
    for read in (lambda: write_feature_manifest(split[0], sorted(split[1].glob("*.parquet")),
                                                tmp_path / "m.json", spec=SPEC),
                 lambda: read_feature_manifest(tmp_path / "old.json")):
        with pytest.raises(CloudFormatError, match="no completeness record .*written by a pcss from before") as caught:
            read()
        assert caught.value.path == str(feats) and str(tile) in str(caught.value)
        assert "delete the feature table and rerun" in str(caught.value)
    assert not (tmp_path / "m.json").exists()


def test_read_tile_points_reads_a_record_less_table_with_a_warning(split):
    feats, tile = _pair(split)
    table = pq.read_table(feats)
    write_feature_parquet(canonical.with_metadata(table, {}), feats)
    with pytest.warns(UserWarning, match="without a completeness record"):
        points = read_tile_points(feats, tile, COLUMNS)
    assert len(points) > 0


def test_the_manifest_reader_checks_every_listed_table(split, tmp_path):
    write_feature_manifest(split[0], sorted(split[1].glob("*.parquet")), tmp_path / "m.json", spec=SPEC)
    feats, _ = _pair(split, "1_0")
    table = pq.read_table(feats)
    write_feature_parquet(canonical.with_metadata(table.slice(0, 10), canonical.metadata(table)), feats)
    with pytest.raises(CloudFormatError, match="1_0.parquet: feature table of tile .*1_0.parquet: it has 10 rows"):
        read_feature_manifest(tmp_path / "m.json")
