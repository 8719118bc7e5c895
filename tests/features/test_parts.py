"""Feature jobs over groups of tiles: ``tile_parts`` groups a tiled folder's tiles by point
count, ``write_feature_part`` writes their tables into a folder that appears only whole, with
tables identical to those computed one tile at a time."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pyarrow.parquet as pq
import pytest

from pcss.errors import CloudFormatError
from pcss.features.tiles import tile_feature_table, write_feature_part
from pcss.io import canonical
from pcss.io.atomic import atomic_dir
from pcss.io.parquet import read_parquet, write_parquet
from pcss.io.tiles import MANIFEST, core_points, tile_parts


def _folder(tmp_path, points):
    (tmp_path / MANIFEST).write_text(json.dumps(
        {"tiles": [{"file": f"{i}_0.parquet", "points": n} for i, n in enumerate(points)]}))
    return tmp_path


@pytest.mark.parametrize("points, min_points, parts", [
    ([10, 20, 30, 40], 1, [["0_0"], ["1_0"], ["2_0"], ["3_0"]]),        # one job per tile
    ([10, 20, 30, 40], 30, [["0_0", "1_0"], ["2_0"], ["3_0"]]),
    ([10, 20, 30, 40], 1000, [["0_0", "1_0", "2_0", "3_0"]]),          # the rest, under the bar
    ([500, 5, 5, 500, 1], 500, [["0_0"], ["1_0", "2_0", "3_0"], ["4_0"]]),
])
def test_tiles_are_grouped_in_order_until_the_bar(tmp_path, points, min_points, parts):
    assert tile_parts(_folder(tmp_path, points), min_points) == parts


@pytest.mark.parametrize("entry", [{"file": "0_0.parquet"}, {"file": "0_0.parquet", "points": "9"},
                                   {"file": "0_0.parquet", "points": -1}, {"points": 3}, "0_0.parquet"])
def test_a_manifest_entry_without_a_point_count_is_refused_naming_the_manifest(tmp_path, entry):
    (tmp_path / MANIFEST).write_text(json.dumps({"tiles": [entry]}))
    with pytest.raises(CloudFormatError, match="point count") as caught:
        tile_parts(tmp_path, 10)
    assert str(tmp_path / MANIFEST) in str(caught.value)


def _tile(seed, n=300):
    rng = np.random.default_rng(seed)
    xyz = rng.uniform(0, [5, 5, 1], size=(n, 3))
    return canonical.make_table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                                 "class": rng.integers(0, 3, n), "point_index": np.arange(n),
                                 "core": (xyz[:, 0] < 4).astype(np.uint8)})


def test_a_part_holds_each_tiles_table_as_computed_alone(tmp_path):
    files = []
    for i in range(3):
        write_parquet(_tile(i), tmp_path / "tiles" / f"{i}_0.parquet")
        files.append(tmp_path / "tiles" / f"{i}_0.parquet")
    done = []
    written = write_feature_part(files, tmp_path / "part0", "r1", ["planarity", "linearity"], threads=1,
                                 progress=done.append)
    assert [p.name for p in written] == ["0_0.parquet", "1_0.parquet", "2_0.parquet"]
    assert sorted(p.name for p in (tmp_path / "part0").iterdir()) == [p.name for p in written]
    assert sum(done) == sum(core_points(f) for f in files) == sum(int((_tile(i)["core"].to_numpy() == 1).sum())
                                                                   for i in range(3))
    for f, table in zip(files, written):
        alone = tile_feature_table(read_parquet(f), "r1", ["planarity", "linearity"], threads=1, tile_file=f)
        stored = pq.read_table(table)
        assert stored.schema.equals(alone.schema) and canonical.metadata(stored) == canonical.metadata(alone)
        for name in alone.column_names:     # NaN (buffer rows) equal to NaN
            np.testing.assert_array_equal(stored[name].to_numpy(), alone[name].to_numpy())


def test_a_part_that_fails_halfway_leaves_no_folder_and_the_old_one_whole(tmp_path):
    write_parquet(_tile(0), tmp_path / "0_0.parquet")
    (tmp_path / "1_0.parquet").write_bytes(b"not parquet")
    out = tmp_path / "part0"
    out.mkdir()
    (out / "kept.txt").write_text("before")
    with pytest.raises(CloudFormatError, match="1_0.parquet"):
        write_feature_part([tmp_path / "0_0.parquet", tmp_path / "1_0.parquet"], out, "r1", ["planarity"])
    assert [p.name for p in out.iterdir()] == ["kept.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["0_0.parquet", "1_0.parquet", "part0"]


def test_a_new_folder_replaces_the_old_one(tmp_path):
    out = tmp_path / "part0"
    for text in ("first", "second"):
        with atomic_dir(out) as tmp:
            (tmp / "a.txt").write_text(text)
    assert [p.name for p in out.iterdir()] == ["a.txt"] and (out / "a.txt").read_text() == "second"
    assert [p.name for p in tmp_path.iterdir()] == ["part0"]


def test_the_next_write_removes_a_killed_writers_folder_and_leaves_a_live_ones(tmp_path):
    out = tmp_path / "part0"
    code = textwrap.dedent(f"""
        import os, signal, sys
        from pcss.io.atomic import atomic_dir
        with atomic_dir({str(out)!r}) as tmp:
            (tmp / "t.parquet").write_bytes(b"x" * 1000)
            if sys.argv[1] == "kill":
                os.kill(os.getpid(), signal.SIGKILL)
            print("writing", flush=True)
            sys.stdin.readline()
    """)
    assert subprocess.run([sys.executable, "-c", code, "kill"]).returncode == -9
    (stale,) = tmp_path.iterdir()
    assert stale.name.startswith(".part0.") and (stale / "t.parquet").is_file()
    live = subprocess.Popen([sys.executable, "-c", code, "wait"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert live.stdout.readline() == "writing\n"     # its start removed the killed one's
        (busy,) = tmp_path.iterdir()
        assert busy != stale
        with atomic_dir(out) as tmp:
            (tmp / "mine.txt").write_text("mine")
        assert busy.is_dir()                             # a live writer's folder is left alone
    finally:
        live.communicate("go\n", timeout=60)
    assert live.returncode == 0
    assert [p.name for p in tmp_path.iterdir()] == ["part0"] and [p.name for p in out.iterdir()] == ["t.parquet"]


def test_a_file_where_the_folder_goes_is_refused(tmp_path):
    (tmp_path / "part0").write_text("a file")
    with pytest.raises(NotADirectoryError):
        with atomic_dir(tmp_path / "part0"):
            pass
    assert (tmp_path / "part0").read_text() == "a file"
