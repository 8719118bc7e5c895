"""Every reader on the real samples in ../shared/data (counts and histograms from its README),
plus the formats that have no real sample (Vaihingen, Toronto-3D and Paris-CARLA-3D PLY) on small
files built here in their published layouts."""

from __future__ import annotations

import gzip
import struct

import laspy
import numpy as np
import plyfile
import pytest

import pcss.io as io


def histogram(table, column="label"):
    values, counts = np.unique(table.column(column).to_numpy(), return_counts=True)
    return {int(v): int(c) for v, c in zip(values, counts)}


def elevation_deg(table):
    xyz = np.column_stack([table.column(a).to_numpy() for a in "xyz"])
    r = np.linalg.norm(xyz, axis=1)
    out = np.full(len(r), np.nan)
    out[r > 0] = np.degrees(np.arcsin(xyz[r > 0, 2] / r[r > 0]))
    return out


# ----------------------------------------------------------------------------- Autzen LAS

def test_autzen_las(shared_data):
    path = shared_data / "als" / "autzen_class.las"
    table = io.read(path)
    assert table.num_rows == 110_000
    assert histogram(table) == {1: 3_499, 2: 3_147, 5: 36_768, 6: 66_586}
    for name in ("intensity", "red", "green", "blue", "return_number", "number_of_returns",
                 "gps_time", "scan_angle"):
        assert name in table.column_names
    meta = io.metadata(table)
    assert meta["source"] == str(path)
    assert meta["las"]["point_format"] == 3 and meta["las"]["version"] == "1.2"
    assert meta["las"]["scales"] == [0.01, 0.01, 0.01]


def test_autzen_unit_from_geokeys(shared_data):
    # The sample README says "US survey feet", but the file itself says international foot:
    # ProjLinearUnitsGeoKey (3076) = 9002 and the WKT has UNIT["foot",0.3048,EPSG 9002]; its
    # false easting 1312335.958005249 is exactly 400000 m / 0.3048 (EPSG:2994, Oregon GIC
    # Lambert (ft), an international-foot CRS). The reader reports what the file says.
    table = io.read(shared_data / "als" / "autzen_class.las")
    assert io.metadata(table)["unit"] == "foot"
    assert 'UNIT["foot",0.3048' in io.metadata(table)["crs"]


def test_autzen_streaming_matches_whole_read(shared_data):
    path = shared_data / "als" / "autzen_class.las"
    chunks = list(io.iter_chunks(path, chunk_points=40_000))
    assert [c.num_rows for c in chunks] == [40_000, 40_000, 30_000]
    assert io.concat(chunks).equals(io.read(path))


# ----------------------------------------------------------------------------- Oakland text

def test_oakland(shared_data):
    table = io.read(shared_data / "mls" / "oakland_part3_an.xyz_label_conf")
    assert table.num_rows == 100_000
    counts = histogram(table)
    expected = {1203: 50_984, 1300: 26_847, 1200: 9_524, 1400: 3_074, 1101: 2_538, 1103: 803, 1001: 1_854}
    assert {k: counts[k] for k in expected} == expected
    assert str(table.schema.field("label").type) == "int32"
    assert io.metadata(table)["unit"] == "m"
    assert set(np.unique(table.column("confidence").to_numpy())) <= {0.0, 1.0, 2.0}


# ----------------------------------------------------------------------------- RELLIS-3D

RELLIS_HISTOGRAM = {0: 68_284, 3: 18_040, 4: 17_872, 17: 1_310, 18: 595, 19: 3_360,
                    23: 20_242, 31: 1_269, 33: 100}


def test_rellis_scan(shared_data):
    table = io.read(shared_data / "scans" / "rellis3d" / "000104.bin")
    assert table.num_rows == 131_072
    assert histogram(table) == RELLIS_HISTOGRAM
    xyz = np.column_stack([table.column(a).to_numpy() for a in "xyz"])
    assert int(np.all(xyz == 0, axis=1).sum()) == 53_364


def test_rellis_grid_order_is_ring_fastest(shared_data):
    # Measured: within a true ring the elevation asin(z/r) is constant. Grouping point i into
    # ring i % 64 (column-major, DATASETS.md) gives rings constant to well under 0.01 degree;
    # the README's "row-major by ring" (ring i // 2048) gives rows spread over degrees.
    path = shared_data / "scans" / "rellis3d" / "000104.bin"
    table = io.read(path, grid={"rings": 64, "columns": 2048, "order": "column_major"})
    ring, column = table.column("ring").to_numpy(), table.column("column").to_numpy()
    assert np.array_equal(ring[:66], np.r_[np.arange(64), 0, 1])
    assert column.max() == 2047 and ring.max() == 63
    elevation = elevation_deg(table)
    by_ring = [elevation[ring == r] for r in range(64)]
    assert max(np.nanstd(e) for e in by_ring) < 0.01
    means = np.array([np.nanmean(e) for e in by_ring])
    assert np.all(np.diff(means) < 0)  # ring 0 is the top beam (about +17 degrees)
    assert 16.5 < means[0] < 17.5 and -17 < means[-1] < -16

    rows = io.read(path, grid={"rings": 64, "columns": 2048, "order": "row_major"})
    row = rows.column("ring").to_numpy()
    assert np.mean([np.nanstd(elevation[row == r]) for r in range(64)]) > 1.0


# ----------------------------------------------------------------------------- SemanticKITTI

def test_semantickitti_scan(shared_data):
    scan = shared_data / "scans" / "semantickitti" / "00" / "velodyne" / "000000.bin"
    table = io.read(scan, require_labels=True)  # labels found in the sibling labels/ folder
    assert table.num_rows == 124_668
    raw = np.fromfile(shared_data / "scans" / "semantickitti" / "00" / "labels" / "000000.label", "<u4")
    assert np.array_equal(table.column("label").to_numpy(), raw & 0xFFFF)
    assert np.array_equal(table.column("instance").to_numpy(), raw >> 16)
    counts = histogram(table)
    expected = {40: 34_228, 70: 27_123, 48: 26_360, 50: 18_268, 10: 4_234, 44: 3_268, 72: 2_964}
    assert {k: counts[k] for k in expected} == expected
    assert max(counts) < 2 ** 16
    assert (table.column("instance").to_numpy() > 0).any()
    assert io.metadata(table)["labels"].endswith("labels/000000.label")


def test_semantickitti_without_labels(shared_data, tmp_path):
    scan = tmp_path / "000000.bin"
    scan.write_bytes((shared_data / "scans" / "semantickitti" / "00" / "velodyne" / "000000.bin").read_bytes())
    table = io.read(scan)
    assert "label" not in table.column_names and table.num_rows == 124_668


# ----------------------------------------------------------------------------- no real sample

def test_vaihingen_pts_and_gz(tmp_path):
    lines = "497074.93 5419772.04 266.04 48 1 1 5\n497075.01 5419772.10 266.10 12 2 2 8\n"
    (tmp_path / "train.pts").write_text(lines)
    with gzip.open(tmp_path / "eval.pts.gz", "wt") as f:
        f.write("".join(line.rsplit(" ", 1)[0] + "\n" for line in lines.splitlines()))
    train, evaluation = io.read(tmp_path / "train.pts"), io.read(tmp_path / "eval.pts.gz")
    assert train.column("label").to_pylist() == [5, 8]
    assert train.column("x").to_pylist() == [497074.93, 497075.01]
    assert train.column("return_number").to_pylist() == [1, 2]
    assert "label" not in evaluation.column_names and evaluation.num_rows == 2
    assert io.metadata(train)["unit"] == "m"


def test_text_with_column_spec(tmp_path):
    path = tmp_path / "cloud.csv"
    path.write_text("x,y,z,r,junk,class_id\n1.5,2,3,0.25,9,4\n4,5,6,0.5,9,7\n")
    table = io.read(path, columns=["x", "y", "z", "intensity", "skip", "label"], delimiter=",", skip_rows=1)
    assert table.column_names == ["x", "y", "z", "intensity", "label"]
    assert table.column("label").to_pylist() == [4, 7]
    assert table.column("intensity").to_pylist() == [0.25, 0.5]


def toronto_like(path, n=20, label=None):
    """A PLY with Toronto-3D's CloudCompare export fields and dtypes (label as float32)."""
    rng = np.random.default_rng(3)
    data = np.zeros(n, dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("red", "u1"), ("green", "u1"),
                              ("blue", "u1"), ("scalar_Intensity", "f4"), ("scalar_GPSTime", "f4"),
                              ("scalar_ScanAngleRank", "f4"), ("scalar_Label", "f4")])
    data["x"], data["y"] = 627285 + rng.random(n) * 50, 4841948 + rng.random(n) * 50
    data["red"] = rng.integers(0, 256, n)
    data["scalar_Intensity"] = rng.random(n) * 100
    data["scalar_Label"] = rng.integers(0, 9, n) if label is None else label
    plyfile.PlyData([plyfile.PlyElement.describe(data, "vertex")]).write(str(path))
    return data


def test_toronto_ply_fields(tmp_path):
    data = toronto_like(tmp_path / "L001.ply")
    table = io.read(tmp_path / "L001.ply")
    assert table.column_names == ["x", "y", "z", "red", "green", "blue", "intensity", "gps_time",
                                  "scan_angle", "label"]
    assert np.array_equal(table.column("label").to_numpy(), data["scalar_Label"].astype(int))
    assert np.array_equal(table.column("x").to_numpy(), data["x"])


def test_paris_carla_ply_fields(tmp_path):
    n = 10
    data = np.zeros(n, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u1"), ("green", "u1"),
                              ("blue", "u1"), ("intensity", "f4"), ("semantic", "u4"), ("instance", "u4"),
                              ("timestamp", "f8")])
    data["semantic"], data["instance"], data["timestamp"] = np.arange(n), np.arange(n) * 7, 0.5
    plyfile.PlyData([plyfile.PlyElement.describe(data, "vertex")], text=True).write(str(tmp_path / "S0.ply"))
    table = io.read(tmp_path / "S0.ply")
    assert table.column("label").to_pylist() == list(range(n))
    assert table.column("instance").to_pylist() == [7 * i for i in range(n)]
    assert table.column("timestamp").to_pylist() == [0.5] * n  # unknown numeric fields pass through


def test_ply_field_map_override(tmp_path):
    toronto_like(tmp_path / "t.ply")
    table = io.read(tmp_path / "t.ply", fields={"label": None, "class": "scalar_Label"})
    assert "label" not in table.column_names and "class" in table.column_names


# ----------------------------------------------------------------------------- LAS units

def las_with_vlrs(path, vlrs):
    header = laspy.LasHeader(point_format=1, version="1.2")
    header.vlrs.extend(vlrs)
    data = laspy.LasData(header=header, points=laspy.ScaleAwarePointRecord.zeros(2, header=header))
    data.write(str(path))
    return path


@pytest.mark.parametrize("code,unit", [(9001, "m"), (9002, "foot"), (9003, "us_survey_foot")])
def test_las_unit_from_geokey(tmp_path, code, unit):
    keys = laspy.vlrs.known.GeoKeyDirectoryVlr()
    keys.parse_record_data(struct.pack("<8H", 1, 1, 0, 1, 3076, 0, 1, code))
    assert io.metadata(io.read(las_with_vlrs(tmp_path / "k.las", [keys])))["unit"] == unit


@pytest.mark.parametrize("wkt_unit,unit", [
    ('UNIT["metre",1,AUTHORITY["EPSG","9001"]]', "m"),
    ('UNIT["US survey foot",0.3048006096012192,AUTHORITY["EPSG","9003"]]', "us_survey_foot"),
    ('UNIT["foot",0.3048]', "foot"),
])
def test_las_unit_from_wkt(tmp_path, wkt_unit, unit):
    wkt = ('PROJCS["test",GEOGCS["NAD83",DATUM["D",SPHEROID["GRS 1980",6378137,298.257222101]],'
           f'PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],{wkt_unit}]')
    path = las_with_vlrs(tmp_path / "w.las", [laspy.vlrs.known.WktCoordinateSystemVlr(wkt)])
    table = io.read(path)
    assert io.metadata(table)["unit"] == unit and io.metadata(table)["crs"] == wkt


def test_las_unit_unknown_without_crs(tmp_path):
    assert io.metadata(io.read(las_with_vlrs(tmp_path / "n.las", [])))["unit"] == "unknown"
