"""Edge values that once hung or passed unchecked (issue 24): huge coordinates in a LAS write, an
infinite unit factor, and a scan read without its labels."""

import numpy as np
import pytest

from pcss import io
from pcss.errors import CloudFormatError, ConfigError
from pcss.io.canonical import make_table
from pcss.io.kitti import read_kitti
from pcss.io.units import unit_factor


def _table(x):
    x = np.asarray(x, np.float64)
    return make_table({"x": x, "y": np.zeros_like(x), "z": np.zeros_like(x)}, {"unit": "m"})


def test_coordinates_near_the_float_limit_write_without_overflowing(tmp_path):
    out = tmp_path / "far.las"
    io.write(_table([-1.5e308, -1.5e308]), out)     # halves: min + max would be -inf
    assert io.read(out).num_rows == 2


def test_an_extent_las_cannot_hold_is_refused_naming_the_file(tmp_path):
    out = tmp_path / "wide.las"
    with pytest.raises(CloudFormatError, match=r"wide\.las: x spans .* LAS's 32-bit"):
        io.write(_table([-1e300, 1e300]), out)
    assert not out.exists()


@pytest.mark.parametrize("bad", [float("inf"), float("nan"), 0.0, -2.0])
def test_a_unit_factor_must_be_positive_and_finite(bad):
    with pytest.raises(ConfigError, match="--to-metres must be a positive finite number"):
        unit_factor(to_metres=bad)


def test_a_scan_read_without_labels_ignores_a_damaged_label_file(tmp_path):
    scan = tmp_path / "000000.bin"
    np.arange(40, dtype=np.float32).reshape(10, 4).tofile(scan)
    np.zeros(3, np.uint32).tofile(tmp_path / "000000.label")     # 3 labels for 10 points
    with pytest.raises(CloudFormatError, match="000000"):
        read_kitti(scan)
    table = read_kitti(scan, read_labels=False)
    assert table.num_rows == 10 and "label" not in table.column_names
