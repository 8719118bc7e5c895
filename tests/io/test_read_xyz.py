"""io.read_xyz: the coordinates, intensity and metadata that io.read gives, and its errors;
LAS/LAZ without building the table."""

from __future__ import annotations

import struct

import numpy as np
import pytest

import pcss.io as io
from pcss.errors import CloudFormatError


def _cloud(n=200, seed=0, **extra):
    rng = np.random.default_rng(seed)
    columns = {"x": 500_000 + rng.random(n) * 100, "y": 5_400_000 + rng.random(n) * 100,
               "z": rng.random(n) * 30, "intensity": rng.integers(0, 65_535, n), **extra}
    return io.make_table(columns, {"dataset": "synthetic", "unit": "m", "offset": [10.0, 20.0, 0.5]})


def _written(tmp_path, name, table=None, **opts):
    path = tmp_path / name
    io.write(_cloud() if table is None else table, path, **opts)
    return path


def _assert_as_read(path):
    table = io.read(path)
    for asked in (False, True):
        xyz, intensity, meta = io.read_xyz(path, intensity=asked)
        want = np.column_stack([table.column(c).to_numpy() for c in "xyz"])
        assert xyz.dtype == np.float64 and xyz.shape == want.shape
        assert np.array_equal(xyz.view(np.uint64), want.view(np.uint64))   # the same bits
        if asked and "intensity" in table.column_names:
            assert intensity.dtype == np.float32
            assert np.array_equal(intensity, table.column("intensity").to_numpy())
        else:
            assert intensity is None
        assert meta == io.metadata(table)


@pytest.mark.parametrize("name,opts", [
    ("a.las", {}), ("a.laz", {}), ("a.las", {"version": "1.2", "point_format": 1}),
    ("a.las", {"version": "1.2", "point_format": 0}), ("a.ply", {}), ("a.parquet", {})])
def test_as_read(tmp_path, name, opts):
    _assert_as_read(_written(tmp_path, name, **opts))


@pytest.mark.parametrize("name", ["a.las", "a.ply"])
def test_a_cloud_without_intensities(tmp_path, name):
    """Every LAS point format holds intensities (here zeros, as read gives them); a PLY
    without them gives None."""
    path = _written(tmp_path, name, io.make_table({c: np.arange(5.0) for c in "xyz"}))
    _assert_as_read(path)
    assert (io.read_xyz(path, intensity=True)[1] is None) == (name == "a.ply")


def test_las_with_canonical_extra_bytes_goes_through_the_table(tmp_path):
    """A label beside the classification (extra bytes named like a canonical column)."""
    rng = np.random.default_rng(1)
    table = _cloud(label=rng.integers(1000, 1500, 200), **{"class": rng.integers(0, 5, 200)})
    path = _written(tmp_path, "a.las", table)
    assert "label" in io.read(path).column_names
    _assert_as_read(path)


def test_a_las_without_points(tmp_path):
    _assert_as_read(_written(tmp_path, "a.las", io.make_table({c: np.empty(0) for c in "xyz"})))


def test_real_las(shared_data):
    _assert_as_read(shared_data / "als" / "autzen_class.las")


def _error(read, path):
    with pytest.raises(CloudFormatError) as info:
        read(path)
    return str(info.value)


def test_nan_coordinates_in_a_las_file(tmp_path):
    path = _written(tmp_path, "a.las")
    data = bytearray(path.read_bytes())
    data[131:139] = struct.pack("<d", float("nan"))   # the x scale
    path.write_bytes(bytes(data))
    message = _error(io.read_xyz, path)
    assert message == _error(io.read, path) and "NaN or infinite x coordinates" in message


@pytest.mark.parametrize("content", [b"", b"not a las file" * 20])
def test_bad_files_give_reads_errors(tmp_path, content):
    path = tmp_path / "bad.las"
    path.write_bytes(content)
    assert _error(io.read_xyz, path) == _error(io.read, path)
    assert _error(io.read_xyz, tmp_path / "missing.las") == _error(io.read, tmp_path / "missing.las")
