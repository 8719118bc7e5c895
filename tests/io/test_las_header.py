"""LAS headers: the GeoTIFF key records survive a LAS to LAS write; a header that undercounts is refused."""

from __future__ import annotations

import laspy
import numpy as np

from pcss import io


def _projection(path):
    return {v.record_id: v.record_data_bytes() for v in laspy.open(path).header.vlrs
            if v.user_id == "LASF_Projection"}


def test_geotiff_keys_survive_a_las_to_las_write(tmp_path):
    header = laspy.LasHeader(point_format=3, version="1.2")
    # GeoKeyDirectory: version 1.1.0, 2 keys: ProjectedCSTypeGeoKey = 2994, ProjLinearUnitsGeoKey = 9002 (foot)
    keys = np.array([1, 1, 0, 2, 3072, 0, 1, 2994, 3076, 0, 1, 9002], "<u2").tobytes()
    header.vlrs.append(laspy.VLR("LASF_Projection", 34735, "GeoKeyDirectoryTag", keys))
    header.vlrs.append(laspy.VLR("LASF_Projection", 34736, "GeoDoubleParamsTag", np.array([0.3048]).tobytes()))
    header.vlrs.append(laspy.VLR("LASF_Projection", 34737, "GeoAsciiParamsTag", b"NAD83 / Oregon GIC Lambert (ft)|\x00"))
    las = laspy.LasData(header)
    rng = np.random.default_rng(0)
    las.x, las.y, las.z = rng.random(50) * 100, rng.random(50) * 100, rng.random(50)
    las.classification = rng.integers(1, 7, 50).astype(np.uint8)
    src = tmp_path / "src.las"
    las.write(src)
    table = io.read(src)
    assert io.metadata(table)["unit"] == "foot"
    out = tmp_path / "out.las"
    io.write(table, out)
    assert _projection(out) == _projection(src) and set(_projection(src)) == {34735, 34736, 34737}
    assert io.metadata(io.read(out))["unit"] == "foot"


def test_a_header_that_undercounts_its_points_is_an_error_not_a_short_read(tmp_path):
    import struct

    import pytest

    from pcss.errors import CloudFormatError

    las = laspy.LasData(laspy.LasHeader(point_format=1, version="1.2"))
    las.x, las.y, las.z = np.arange(100.0), np.arange(100.0), np.zeros(100)
    path = tmp_path / "under.las"
    las.write(path)
    assert io.read(path).num_rows == 100
    with open(path, "r+b") as fh:      # LAS 1.2: the legacy point count, uint32 at byte 107
        fh.seek(107)
        fh.write(struct.pack("<I", 90))
    with pytest.raises(CloudFormatError, match="header says 90 points but the file holds 100"):
        io.read(path)
