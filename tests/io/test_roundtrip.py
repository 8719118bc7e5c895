"""Read, write, read gives an identical table, for every writable format, on real and small
synthetic tables; the LAS writer is deterministic to the byte."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

import pcss.io as io


def assert_same(a: pa.Table, b: pa.Table) -> None:
    """Same columns, order, dtypes and values (metadata such as source may differ)."""
    assert a.schema.names == b.schema.names
    assert [f.type for f in a.schema] == [f.type for f in b.schema]
    assert a.replace_schema_metadata(None).equals(b.replace_schema_metadata(None))


def roundtrip(table, path, **opts):
    io.write(table, path, **opts)
    return io.read(path)


@pytest.fixture(scope="module")
def autzen(shared_data):
    return io.read(shared_data / "als" / "autzen_class.las")


@pytest.fixture(scope="module")
def kitti(shared_data):
    return io.read(shared_data / "scans" / "semantickitti" / "00" / "velodyne" / "000000.bin")


def synthetic(n=64, seed=0):
    """Every canonical column plus extra numeric columns of assorted dtypes."""
    rng = np.random.default_rng(seed)
    columns = {
        "x": 500_000 + rng.random(n) * 100, "y": 5_400_000 + rng.random(n) * 100, "z": rng.random(n) * 30,
        "intensity": rng.integers(0, 65_535, n), "red": rng.integers(0, 65_535, n),
        "green": rng.integers(0, 256, n), "blue": rng.integers(0, 256, n),
        "return_number": rng.integers(1, 4, n), "number_of_returns": np.full(n, 3),
        "gps_time": 1e5 + rng.random(n), "scan_angle": rng.integers(-30, 30, n),
        "label": rng.integers(0, 20, n), "class": rng.integers(0, 4, n),
        "instance": rng.integers(0, 1000, n), "confidence": rng.random(n).astype(np.float32),
        "height_above_ground": rng.random(n), "segment": rng.integers(-5, 10**10, n),
        "flag": rng.integers(0, 2, n).astype(np.uint8),
    }
    return io.make_table(columns, {"dataset": "synthetic", "unit": "m", "class_names": ["a", "b"]})


def quantised(table, path):
    """A synthetic table as it comes out of LAS once (coordinates on the file's integer grid)."""
    io.write(table, path)
    return io.read(path)


# ----------------------------------------------------------------------------- LAS / LAZ

@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_las_real_roundtrip(autzen, tmp_path, suffix):
    back = roundtrip(autzen, tmp_path / f"a{suffix}")
    assert_same(autzen, back)
    assert io.metadata(back)["las"]["point_format"] == 3
    assert io.metadata(back)["unit"] == "foot"


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_las_byte_identical(autzen, tmp_path, suffix):
    io.write(autzen, tmp_path / f"a{suffix}")
    io.write(autzen, tmp_path / f"b{suffix}")
    assert (tmp_path / f"a{suffix}").read_bytes() == (tmp_path / f"b{suffix}").read_bytes()


@pytest.mark.parametrize("version,point_format", [("1.4", None), ("1.4", 8), ("1.2", None), ("1.2", 1)])
def test_las_synthetic_roundtrip(tmp_path, version, point_format):
    table = synthetic()
    first = io.read(_write(table, tmp_path / "first.las", version, point_format))
    # Columns the point format lacks (colour in format 1) travel as extra bytes, same names;
    # LAS always holds its format's standard fields (format 8 adds NIR).
    assert set(first.column_names) == set(table.column_names) | ({"nir"} if point_format == 8 else set())
    # LAS stores coordinates on a 1 mm grid when the table has no LAS metadata.
    assert np.abs(first.column("x").to_numpy() - table.column("x").to_numpy()).max() <= 0.0005 + 1e-9
    assert np.array_equal(first.column("class").to_numpy(), table.column("class").to_numpy())
    assert np.array_equal(first.column("label").to_numpy(), table.column("label").to_numpy())
    assert io.metadata(first)["class_names"] == ["a", "b"]
    second = io.read(_write(first, tmp_path / "second.laz", None, None))
    assert_same(first, second)
    _write(first, tmp_path / "third.laz", None, None)
    assert (tmp_path / "second.laz").read_bytes() == (tmp_path / "third.laz").read_bytes()


def _write(table, path, version, point_format):
    io.write(table, path, version=version, point_format=point_format)
    return path


def test_las_classification_falls_back_to_label(tmp_path):
    table = synthetic().drop_columns(["class"])
    back = io.read(_write(table, tmp_path / "a.las", None, None))
    assert "class" not in back.column_names
    assert np.array_equal(back.column("label").to_numpy(), table.column("label").to_numpy())


def test_las_scan_angle_in_degrees(tmp_path):
    table = io.make_table({"x": [0.0, 1.0], "y": [0.0, 1.0], "z": [0.0, 1.0], "scan_angle": [-12.006, 30.0]})
    back = io.read(_write(table, tmp_path / "a.las", "1.4", 6))
    assert np.allclose(back.column("scan_angle").to_numpy(), [-12.006, 30.0], atol=1e-5)


# ----------------------------------------------------------------------------- PLY

@pytest.mark.parametrize("binary", [True, False])
def test_ply_real_roundtrip(autzen, kitti, tmp_path, binary):
    for name, table in (("autzen", autzen), ("kitti", kitti)):
        back = roundtrip(table, tmp_path / f"{name}.ply", binary=binary)
        assert_same(table, back)
    assert io.metadata(back)["unit"] == "m"


@pytest.mark.parametrize("binary", [True, False])
def test_ply_synthetic_roundtrip(tmp_path, binary):
    table = synthetic()
    back = roundtrip(table, tmp_path / "s.ply", binary=binary)
    assert_same(table, back)
    assert io.metadata(back)["class_names"] == ["a", "b"]
    assert_same(back, roundtrip(back, tmp_path / "s2.ply", binary=binary))


def test_ply_uses_compact_types(tmp_path):
    table = io.make_table({"x": [0.5, 1.0], "y": [0.0, 1.0], "z": [0.0, 1.0],
                           "red": [0, 255], "label": [1, 8], "intensity": [0.25, 1.0]})
    io.write(table, tmp_path / "c.ply")
    header = (tmp_path / "c.ply").read_bytes().split(b"end_header")[0].decode()
    assert "property uchar red" in header and "property uchar label" in header
    assert "property float x" in header


def test_empty_table_roundtrips(autzen, tmp_path):
    table = io.make_table({"x": np.zeros(0), "y": np.zeros(0), "z": np.zeros(0), "label": np.zeros(0, int)})
    for name in ("e.ply", "e.parquet"):
        assert_same(table, roundtrip(table, tmp_path / name))
    # LAS always holds its format's standard fields, so start from a table read from LAS.
    empty_las = io.with_metadata(autzen.slice(0, 0), io.metadata(autzen))
    assert_same(empty_las, roundtrip(empty_las, tmp_path / "e.las"))


# ----------------------------------------------------------------------------- KITTI

def test_kitti_real_roundtrip_into_layout(kitti, tmp_path):
    scan = tmp_path / "sequences" / "00" / "velodyne" / "000000.bin"
    back = roundtrip(kitti, scan)
    assert (tmp_path / "sequences" / "00" / "labels" / "000000.label").is_file()
    assert not scan.with_suffix(".label").exists()
    assert_same(kitti, back)


def test_kitti_rellis_roundtrip_beside(shared_data, tmp_path):
    table = io.read(shared_data / "scans" / "rellis3d" / "000104.bin")
    back = roundtrip(table, tmp_path / "000104.bin")
    assert (tmp_path / "000104.label").is_file()
    assert_same(table, back)
    assert (tmp_path / "000104.bin").read_bytes() == (shared_data / "scans" / "rellis3d" / "000104.bin").read_bytes()


def test_kitti_synthetic_roundtrip(tmp_path):
    rng = np.random.default_rng(1)
    n = 100
    table = io.make_table({
        "x": rng.random(n).astype(np.float32), "y": rng.random(n).astype(np.float32),
        "z": rng.random(n).astype(np.float32), "intensity": rng.random(n).astype(np.float32),
        "label": rng.integers(0, 260, n), "instance": rng.integers(0, 2 ** 16, n)})
    assert_same(table, roundtrip(table, tmp_path / "scan.bin"))
    unlabelled = table.select(["x", "y", "z", "intensity"])
    assert_same(unlabelled, roundtrip(unlabelled, tmp_path / "other" / "scan.bin"))
    assert not (tmp_path / "other" / "scan.label").exists()


# ----------------------------------------------------------------------------- Parquet

def test_parquet_roundtrip(autzen, kitti, tmp_path):
    for name, table in (("autzen", autzen), ("kitti", kitti), ("synthetic", synthetic())):
        back = roundtrip(table, tmp_path / f"{name}.parquet")
        assert_same(table, back)
        assert {**io.metadata(back), "source": None} == {**io.metadata(table), "source": None}


def test_feature_parquet_roundtrip(tmp_path):
    """Feature tables: the same values (NaN included) and metadata back; no column statistics."""
    import pyarrow.parquet as pq

    from pcss.io.parquet import write_feature_parquet

    rng = np.random.default_rng(2)
    values = rng.random(1000).astype(np.float32)
    values[::7] = np.nan
    table = io.with_metadata(pa.table({"planarity_r1": values, "neighbours_r1": rng.integers(0, 99, 1000,
                                                                                           dtype=np.int32)}),
                             {"features": ["planarity"]})
    write_feature_parquet(table, tmp_path / "f.parquet")
    back = pq.read_table(tmp_path / "f.parquet")
    assert back.schema == table.schema and io.metadata(back) == io.metadata(table)
    for name in table.column_names:
        assert np.array_equal(back.column(name).to_numpy(), table.column(name).to_numpy(), equal_nan=True)
    columns = pq.ParquetFile(tmp_path / "f.parquet").metadata.row_group(0)
    assert all(columns.column(i).statistics is None for i in range(columns.num_columns))


# ----------------------------------------------------------------------------- across formats

def test_text_into_ply_and_las(shared_data, tmp_path):
    oakland = io.read(shared_data / "mls" / "oakland_part3_an.xyz_label_conf")
    assert_same(oakland, roundtrip(oakland, tmp_path / "o.ply"))
    las = quantised(oakland.drop_columns(["label"]), tmp_path / "o.las")  # Oakland ids exceed 255
    assert np.abs(las.column("y").to_numpy() - oakland.column("y").to_numpy()).max() <= 0.0005 + 1e-9
    assert_same(las, roundtrip(las, tmp_path / "o2.las"))
