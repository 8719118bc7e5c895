"""Bad input raises CloudFormatError naming the file and the problem; failed writes leave nothing."""

from __future__ import annotations

import numpy as np
import plyfile
import pytest

import pcss.io as io
from pcss.errors import CloudFormatError


def raises(path, problem, **spec):
    """Read `path` and check the error names the file and contains `problem`."""
    with pytest.raises(CloudFormatError) as info:
        io.read(path, **spec)
    message = str(info.value)
    assert path.name in message and problem in message, message
    return message


def small_table(**extra):
    columns = {"x": [0.0, 1.0, 2.0], "y": [0.0, 1.0, 2.0], "z": [0.0, 0.5, 1.0], **extra}
    return io.make_table(columns)


def assert_folder_empty(folder):
    assert sorted(p.name for p in folder.iterdir()) == []


# ----------------------------------------------------------------------------- empty files

@pytest.mark.parametrize("name,spec", [
    ("empty.las", {}), ("empty.laz", {}), ("empty.ply", {}), ("empty.bin", {}),
    ("empty.xyz_label_conf", {}), ("empty.pts", {}), ("empty.txt", {"columns": ["x", "y", "z"]}),
    ("empty.parquet", {}),
])
def test_empty_file(tmp_path, name, spec):
    path = tmp_path / name
    path.write_bytes(b"")
    with pytest.raises(CloudFormatError) as info:
        io.read(path, **spec)
    assert name in str(info.value)
    assert "empty" in str(info.value) or name.endswith(".parquet")  # Parquet: "not a readable ..."


def test_comments_only_text_is_empty(tmp_path):
    path = tmp_path / "c.xyz_label_conf"
    path.write_text("# header only\n# nothing else\n")
    raises(path, "empty file")


# ----------------------------------------------------------------------------- LAS

def test_truncated_las(shared_data, tmp_path):
    data = (shared_data / "als" / "autzen_class.las").read_bytes()
    path = tmp_path / "cut.las"
    path.write_bytes(data[: len(data) // 2])
    raises(path, "truncated")
    with pytest.raises(CloudFormatError, match="truncated"):
        list(io.iter_chunks(path, chunk_points=10_000))


def test_truncated_laz(shared_data, tmp_path):
    table = io.read(shared_data / "als" / "autzen_class.las")
    io.write(table, tmp_path / "full.laz")
    data = (tmp_path / "full.laz").read_bytes()
    path = tmp_path / "cut.laz"
    path.write_bytes(data[: len(data) // 2])
    raises(path, "LAS")


def test_garbage_las(tmp_path):
    path = tmp_path / "garbage.las"
    path.write_bytes(b"this is not a las file" * 20)
    raises(path, "not a readable LAS/LAZ file")


@pytest.mark.parametrize("point_format,value", [(3, 32), (6, 256), (6, -1)])
def test_las_classification_out_of_range_leaves_no_file(tmp_path, point_format, value):
    table = small_table(**{"class": [1, 2, value]})
    path = tmp_path / "pred.las"
    with pytest.raises(CloudFormatError) as info:
        io.write(table, path, point_format=point_format, version="1.4")
    assert "pred.las" in str(info.value) and "classification" in str(info.value)
    assert_folder_empty(tmp_path)


def test_failed_write_keeps_existing_file(tmp_path):
    path = tmp_path / "pred.las"
    io.write(small_table(**{"class": [1, 2, 3]}), path)
    before = path.read_bytes()
    with pytest.raises(CloudFormatError):
        io.write(small_table(**{"class": [1, 2, 999]}), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pred.las"]


# ----------------------------------------------------------------------------- PLY

def write_ply(path, text=False, **dtypes):
    data = np.zeros(4, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")] + list(dtypes.items()))
    plyfile.PlyData([plyfile.PlyElement.describe(data, "vertex")], text=text).write(str(path))
    return data


def test_corrupt_ply_header(tmp_path):
    path = tmp_path / "bad.ply"
    write_ply(path)
    path.write_bytes(path.read_bytes().replace(b"property float y", b"property flot y"))
    raises(path, "not a readable PLY file")


def test_not_a_ply(tmp_path):
    path = tmp_path / "bad.ply"
    path.write_bytes(b"hello\x00world")
    raises(path, "not a readable PLY file")


def test_truncated_ply_body(tmp_path):
    path = tmp_path / "cut.ply"
    write_ply(path)
    path.write_bytes(path.read_bytes()[:-6])
    raises(path, "not a readable PLY file")


def test_unknown_field_in_ply_field_map(tmp_path):
    path = tmp_path / "t.ply"
    write_ply(path, scalar_Label="f4")
    message = raises(path, "'semantic_id'", fields={"label": "semantic_id"})
    assert "does not have" in message


def test_non_integer_float_label(tmp_path):
    path = tmp_path / "t.ply"
    data = np.zeros(2, dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("scalar_Label", "f4")])
    data["scalar_Label"] = [1.0, 2.5]
    plyfile.PlyData([plyfile.PlyElement.describe(data, "vertex")]).write(str(path))
    raises(path, "non-integer")


def test_ply_without_vertex_element(tmp_path):
    path = tmp_path / "faces.ply"
    data = np.zeros(2, dtype=[("a", "i4")])
    plyfile.PlyData([plyfile.PlyElement.describe(data, "face")]).write(str(path))
    raises(path, "no 'vertex' element")


def test_ply_missing_coordinates(tmp_path):
    path = tmp_path / "nox.ply"
    data = np.zeros(2, dtype=[("a", "f4"), ("y", "f4"), ("z", "f4")])
    plyfile.PlyData([plyfile.PlyElement.describe(data, "vertex")]).write(str(path))
    raises(path, "missing coordinate")


# ----------------------------------------------------------------------------- KITTI

def test_truncated_bin(tmp_path):
    path = tmp_path / "000000.bin"
    np.zeros((10, 4), "<f4").tofile(path)
    path.write_bytes(path.read_bytes()[:-3])
    raises(path, "not a multiple of 16")


def test_kitti_label_length_mismatch(tmp_path):
    path = tmp_path / "000000.bin"
    np.ones((10, 4), "<f4").tofile(path)
    np.zeros(9, "<u4").tofile(tmp_path / "000000.label")
    with pytest.raises(CloudFormatError) as info:
        io.read(path)
    assert "000000.label" in str(info.value) and "differs from the point count 10" in str(info.value)


def test_kitti_required_labels_missing(tmp_path):
    path = tmp_path / "000000.bin"
    np.ones((10, 4), "<f4").tofile(path)
    raises(path, "no label file", require_labels=True)


def test_kitti_grid_does_not_fit(tmp_path):
    path = tmp_path / "000000.bin"
    np.ones((10, 4), "<f4").tofile(path)
    raises(path, "do not fill a 4 x 4 grid", grid={"rings": 4, "columns": 4})
    raises(path, "grid order", grid={"rings": 2, "columns": 5, "order": "diagonal"})


def test_kitti_nan_coordinates(tmp_path):
    path = tmp_path / "000000.bin"
    points = np.ones((3, 4), "<f4")
    points[1, 0] = np.nan
    points.tofile(path)
    raises(path, "NaN")


def test_kitti_label_out_of_range_leaves_no_files(tmp_path):
    table = small_table(label=[1, 2, 70_000])
    path = tmp_path / "velodyne" / "000000.bin"
    with pytest.raises(CloudFormatError) as info:
        io.write(table, path)
    assert "000000.bin" in str(info.value) and "16 bits" in str(info.value)
    assert_folder_empty(tmp_path)


def test_kitti_failed_label_write_leaves_neither_file(tmp_path):
    # A directory where the label file should go makes the final rename fail.
    (tmp_path / "labels" / "000000.label").mkdir(parents=True)
    with pytest.raises(OSError):
        io.write(small_table(label=[1, 2, 3]), tmp_path / "velodyne" / "000000.bin")
    assert_folder_empty(tmp_path / "velodyne")
    assert [p.name for p in (tmp_path / "labels").iterdir()] == ["000000.label"]


@pytest.mark.parametrize("name,target", [("a.las", "laspy.LasData.write"), ("a.ply", "plyfile.PlyData.write")])
def test_writer_crash_leaves_no_file(tmp_path, monkeypatch, name, target):
    def crash(self, destination, *args, **kwargs):
        with open(destination, "wb") as f:
            f.write(b"partial")
        raise OSError("disk full")
    monkeypatch.setattr(target, crash)
    with pytest.raises((OSError, CloudFormatError)):
        io.write(small_table(label=[1, 2, 3]), tmp_path / name)
    assert_folder_empty(tmp_path)


# ----------------------------------------------------------------------------- text

def test_nan_coordinates_in_text(tmp_path):
    path = tmp_path / "cloud.xyz_label_conf"
    path.write_text("# x y z label conf\n1 2 3 1200 2\n4 nan 6 1200 2\n")
    message = raises(path, "NaN y coordinates")
    assert "data row 2" in message


def test_non_numeric_text(tmp_path):
    path = tmp_path / "cloud.pts"
    path.write_text("1 2 3 10 1 1 5\n1 2 abc 10 1 1 5\n")
    raises(path, "non-numeric value")


def test_text_wrong_column_count(tmp_path):
    path = tmp_path / "cloud.xyz_label_conf"
    path.write_text("1 2 3 1200\n4 5 6 1200\n")
    raises(path, "the file has 4")
    ragged = tmp_path / "ragged.txt"
    ragged.write_text("1 2 3\n4 5 6 7\n")
    raises(ragged, "wrong column count", columns=["x", "y", "z"])


def test_text_short_line(tmp_path):
    path = tmp_path / "short.txt"
    path.write_text("1 2 3 4\n4 5 6\n")
    raises(path, "missing or NaN intensity", columns=["x", "y", "z", "intensity"])


def test_vaihingen_column_count(tmp_path):
    path = tmp_path / "v.pts"
    path.write_text("1 2 3 4 5\n")
    raises(path, "expected 6 or 7 columns")


def test_unknown_column_in_text_spec(tmp_path):
    path = tmp_path / "cloud.txt"
    path.write_text("1 2 3\n4 5 6\n")
    message = raises(path, "names 4 columns", columns=["x", "y", "z", "label"])
    assert "the file has 3" in message


def test_text_without_spec(tmp_path):
    path = tmp_path / "cloud.txt"
    path.write_text("1 2 3\n")
    raises(path, "column spec")


def test_text_non_integer_label(tmp_path):
    path = tmp_path / "cloud.xyz_label_conf"
    path.write_text("1 2 3 1200.5 2\n")
    raises(path, "non-integer")
