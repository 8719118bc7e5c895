"""Small archives in each thesis dataset's real layout, for the download and conversion tests.

Each builder writes the archives of one dataset into ``<mirror>/<dataset>/<archive name>`` (the
layout of a `mirror`, see workflow/schemas/config.schema.yaml) and returns what the converted
tiles must hold per split: the number of points, the set of experiment classes and the set of
native labels. The expected classes are written out by hand from each registry entry's class
map, so a wrong map, split or reader fails the test.

What is real here: file and folder names, member paths (Oakland's Windows backslashes, an
unknown top folder where DATASETS.md does not say), PLY headers and property names and types,
``.bin``/``.label`` pairs (labels with instance ids in the high 16 bits), ASCII columns, the
gzipped Vaihingen evaluation file. Where the real layout is unknown (Dublin City's export,
SZTAKI, Paris file names) the archive follows the documented convention of the registry entry.
"""

from __future__ import annotations

import gzip
import io
import zipfile
from pathlib import Path
from typing import Callable

import numpy as np
import plyfile

Expected = dict[str, dict]  # split -> {"points": int, "classes": set[int], "labels": set[int]}
RNG_SEED = 7
TORONTO_OFFSET = (627285.0, 4841948.0, 0.0)


def _expect(points: int, classes: set[int], labels: set[int]) -> dict:
    return {"points": points, "classes": classes, "labels": labels}


def _labels(rng: np.random.Generator, ids: list[int], n: int) -> np.ndarray:
    """n labels drawn from ids, every id at least once."""
    assert n >= len(ids)
    values = np.concatenate([ids, rng.choice(ids, n - len(ids))])
    return rng.permutation(values)


def _xyz(rng: np.random.Generator, n: int, origin=(0.0, 0.0, 0.0), extent=80.0) -> np.ndarray:
    xyz = rng.uniform(0, extent, (n, 3))
    xyz[:, 2] /= 4
    return xyz + np.asarray(origin)


def _ply_bytes(columns: dict[str, np.ndarray], text: bool = False) -> bytes:
    data = np.empty(len(next(iter(columns.values()))), dtype=[(k, v.dtype) for k, v in columns.items()])
    for key, values in columns.items():
        data[key] = values
    buffer = io.BytesIO()
    plyfile.PlyData([plyfile.PlyElement.describe(data, "vertex")], text=text, byte_order="<").write(buffer)
    return buffer.getvalue()


def _zip(path: Path, members: dict[str, bytes]) -> None:
    """Write a zip whose member names are used verbatim (backslashes included)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, payload in members.items():
            zf.writestr(zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0)), payload,
                        compress_type=zipfile.ZIP_DEFLATED)


def _ascii(rows: np.ndarray, formats: list[str], header: str = "") -> bytes:
    lines = [" ".join(f % v for f, v in zip(formats, row)) for row in rows]
    return (header + "\n".join(lines) + "\n").encode()


# ---------------------------------------------------------------------------------------------
# per dataset


def toronto3d(mirror: Path) -> Expected:
    """Toronto_3D.zip: Toronto_3D/L00N.ply, CloudCompare binary PLY at UTM magnitudes."""
    rng = np.random.default_rng(RNG_SEED)
    split_labels = {"L001": [0, 1, 2, 3, 4], "L002": [0, 1, 7], "L003": [5, 6, 8], "L004": [1, 3]}
    sizes = {"L001": 60, "L002": 40, "L003": 30, "L004": 20}
    members = {}
    for tile, ids in split_labels.items():
        n = sizes[tile]
        xyz = _xyz(rng, n, TORONTO_OFFSET)
        members[f"Toronto_3D/{tile}.ply"] = _ply_bytes({
            "x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
            "red": rng.integers(0, 256, n).astype("u1"), "green": rng.integers(0, 256, n).astype("u1"),
            "blue": rng.integers(0, 256, n).astype("u1"),
            "scalar_Intensity": rng.uniform(0, 2000, n).astype("f4"),
            "scalar_GPSTime": rng.uniform(0, 1e5, n).astype("f4"),
            "scalar_ScanAngleRank": rng.uniform(-30, 30, n).astype("f4"),
            "scalar_Label": _labels(rng, ids, n).astype("f4"),  # CloudCompare stores labels as floats
        })
    _zip(mirror / "toronto3d" / "Toronto_3D.zip", members)
    # eight_class: road 1 -> 0 ... fence 8 -> 7; 0 unclassified ignored
    return {"train": _expect(110, {-1, 0, 1, 2, 3, 4, 5, 7}, {0, 1, 2, 3, 4, 5, 6, 8}),
            "test": _expect(40, {-1, 0, 6}, {0, 1, 7})}


def paris_carla3d(mirror: Path) -> Expected:
    """Six Paris PLY clouds S0..S5 (fields of the third-party loader; names of our convention)."""
    rng = np.random.default_rng(RNG_SEED + 1)
    ids = {"S0": [0, 1, 7, 11], "S3": [18, 22], "S1": [1, 2, 3], "S2": [4, 5], "S4": [6, 8, 9], "S5": [10, 12, 13]}
    members = {}
    for cloud, labels in ids.items():
        n = 25
        xyz = _xyz(rng, n, (650000.0, 6860000.0, 30.0))
        members[f"Paris/{cloud}.ply"] = _ply_bytes({
            "x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
            "red": rng.integers(0, 256, n).astype("u1"), "green": rng.integers(0, 256, n).astype("u1"),
            "blue": rng.integers(0, 256, n).astype("u1"), "intensity": rng.uniform(0, 1, n).astype("f4"),
            "semantic": _labels(rng, labels, n).astype("u4"), "instance": rng.integers(0, 9, n).astype("u4"),
        })
    _zip(mirror / "paris_carla3d" / "paris_carla3d_paris.zip", members)
    # thesis16: 0..10 -> 0..10, 12 traffic sign -> 11, 18 traffic light -> 13, 22 -> 15; wall 11 and sky 13 ignored
    return {"train": _expect(100, {1, 2, 3, 4, 5, 6, 8, 9, 10, 11, -1}, {1, 2, 3, 4, 5, 6, 8, 9, 10, 12, 13}),
            "test": _expect(50, {0, 1, 7, -1, 13, 15}, {0, 1, 7, 11, 18, 22})}


OAKLAND_HEADER = "# synthetic test part\n# format: x y z label confidence\n# 1004 scatter_misc\n"


def oakland(mirror: Path) -> Expected:
    """training.zip / validation.zip / testing.zip with Windows-backslash member names."""
    rng = np.random.default_rng(RNG_SEED + 2)
    parts = {"training": {"oakland_part3_an_training": ([1400, 1004, 1200, 1103], 40)},
             "validation": {"oakland_part3_am": ([1401, 1300, 1203], 30)},
             "testing": {"oakland_part2_ac": ([1400, 1200], 20), "oakland_part3_ak": ([1306, 1100], 10)}}
    for archive, files in parts.items():
        members = {}
        for stem, (ids, n) in files.items():
            rows = np.column_stack([_xyz(rng, n, (100.0, 100.0, 0.0)), _labels(rng, ids, n), np.full(n, 2)])
            members[f"{archive}\\{stem}.xyz_label_conf"] = _ascii(rows, ["%.3f"] * 3 + ["%d", "%d"], OAKLAND_HEADER)
        _zip(mirror / "oakland" / f"{archive}.zip", members)
    # three_class: facade/wall -> 0, scatter_misc/foliage/shrub -> 1, load_bearing/paved_road -> 2
    return {"train": _expect(40, {0, 1, 2, -1}, {1400, 1004, 1200, 1103}),
            "val": _expect(30, {0, 1, 2}, {1401, 1300, 1203}),
            "test": _expect(30, {0, 2, 1, -1}, {1400, 1200, 1306, 1100})}


def vaihingen(mirror: Path) -> Expected:
    """Vaihingen3D_Traininig.pts (sic) and the gzipped Vaihingen3D_EVAL_WITH_REF.pts.gz."""
    rng = np.random.default_rng(RNG_SEED + 3)

    def rows(ids: list[int], n: int) -> bytes:
        xyz = _xyz(rng, n, (497074.93, 5419772.04, 266.04))
        returns = rng.integers(1, 3, n)
        values = np.column_stack([xyz, rng.integers(0, 255, n), np.ones(n), returns, _labels(rng, ids, n)])
        return _ascii(values, ["%.2f"] * 3 + ["%d"] * 4)

    folder = mirror / "vaihingen"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "Vaihingen3D_Traininig.pts").write_bytes(rows(list(range(9)), 45))
    (folder / "Vaihingen3D_EVAL_WITH_REF.pts.gz").write_bytes(gzip.compress(rows([1, 3, 5, 8], 20), mtime=0))
    # three_class: roof/facade -> 0, shrub/tree -> 1, low vegetation/impervious -> 2; 0, 3, 4 ignored
    return {"train": _expect(45, {0, 1, 2, -1}, set(range(9))),
            "test": _expect(20, {2, -1, 0, 1}, {1, 3, 5, 8})}


def semanticposs(mirror: Path) -> Expected:
    """SemanticPOSS_dataset.zip: <top>/sequences/0N/{velodyne,labels,tag}, one frame each."""
    rng = np.random.default_rng(RNG_SEED + 4)
    ids = {"00": [4, 15], "01": [5, 14], "02": [22, 7, 0], "03": [18, 9], "04": [13, 21], "05": [17, 8]}
    members, n = {}, 30
    for seq, labels in ids.items():
        frame = "000000" if seq == "00" else "000001"  # 00 starts at 000000, 01-05 at 000001 [3P]
        base = f"SemanticPOSS_dataset/sequences/{seq}"
        scan = np.column_stack([rng.normal(0, 10, (n, 3)), rng.uniform(0, 30, n)]).astype("<f4")
        semantic = _labels(rng, labels, n).astype("<u4")
        instance = rng.integers(0, 5, n).astype("<u4")
        tag = np.zeros(40 * 1800, dtype=bool)
        tag[rng.choice(tag.size, n, replace=False)] = True
        members[f"{base}/velodyne/{frame}.bin"] = scan.tobytes()
        members[f"{base}/labels/{frame}.label"] = (semantic | (instance << 16)).astype("<u4").tobytes()
        members[f"{base}/tag/{frame}.tag"] = tag.tobytes()
        members[f"{base}/calib.txt"] = b"P0: 1 0 0 0 0 1 0 0 0 0 1 0\n"
        members[f"{base}/poses.txt"] = b"1 0 0 0 0 1 0 0 0 0 1 0\n"
    _zip(mirror / "semanticposs" / "SemanticPOSS_dataset.zip", members)
    # learning14: persons 4, 5 -> 0; trashcan 14 -> 7; building 15 -> 8; wrong label 18 -> ignored
    train = {4, 15, 5, 14, 18, 9, 13, 21, 17, 8}
    return {"train": _expect(5 * n, {0, 8, 7, -1, 4, 6, 11, 10, 3}, train),
            "test": _expect(n, {12, 2, -1}, {22, 7, 0})}


RELLIS_POINTS = 64 * 2048  # Ouster frames are a fixed grid, zero returns included


def _rellis_frame(rng: np.random.Generator, seq: str, ids: list[int]) -> tuple[str, str, bytes, bytes]:
    """One Ouster frame: a full 64 x 2048 grid, 50 returns labelled with `ids`, the rest void."""
    scan = np.zeros((RELLIS_POINTS, 4), dtype="<f4")  # no-return points are (0, 0, 0)
    label = np.zeros(RELLIS_POINTS, dtype="<u4")
    hit = rng.choice(RELLIS_POINTS, 50, replace=False)
    scan[hit, :3] = rng.normal(0, 8, (50, 3))
    label[hit] = _labels(rng, ids, 50)
    scan_rel = f"{seq}/os1_cloud_node_kitti_bin/000000.bin"
    label_rel = f"{seq}/os1_cloud_node_semantickitti_label_id/000000.label"
    return scan_rel, label_rel, scan.tobytes(), label.tobytes()


def rellis3d(mirror: Path) -> Expected:
    """Scans, labels and split lists as three zips, each under the README's Rellis-3D/ folder."""
    rng = np.random.default_rng(RNG_SEED + 5)
    # Frame numbers restart in every sequence, so train holds two scans both named 000000.
    frames = {"train": [("00000", [3, 4]), ("00003", [4])], "val": [("00001", [19])],
              "test": [("00002", [17, 1])]}
    scans, labels, lists = {}, {}, {}
    for split, entries in frames.items():
        lines = []
        for seq, ids in entries:
            scan_rel, label_rel, scan, label = _rellis_frame(rng, seq, ids)
            scans[f"Rellis-3D/{scan_rel}"] = scan
            labels[f"Rellis-3D/{label_rel}"] = label
            lines.append(f"{scan_rel} {label_rel}\n")
        lists[f"Rellis-3D/pt_{split}.lst"] = "".join(lines).encode()
    folder = mirror / "rellis3d"
    _zip(folder / "Rellis_3D_os1_cloud_node_kitti_bin.zip", scans)
    _zip(folder / "Rellis_3D_os1_cloud_node_semantickitti_label_id_20210614.zip", labels)
    _zip(folder / "Rellis_3D_split.zip", lists)
    # learning14: grass 3 -> 0, tree 4 -> 1, bush 19 -> 8, person 17 -> 6; void 0, dirt 1 ignored
    return {"train": _expect(2 * RELLIS_POINTS, {-1, 0, 1}, {0, 3, 4}),
            "val": _expect(RELLIS_POINTS, {-1, 8}, {0, 19}),
            "test": _expect(RELLIS_POINTS, {-1, 6}, {0, 17, 1})}


def dublin_city(mirror: Path) -> Expected:
    """The documented CloudCompare export: PLY tiles with scalar_Label, one folder per area."""
    rng = np.random.default_rng(RNG_SEED + 6)
    tiles = {"train/T_315500_234500_NE.ply": [0, 1, 2, 3], "test_area1/T_315500_233500_NE.ply": [1, 2],
             "test_area2/T_315500_233500_NE.ply": [1, 2], "test_area2/T_316000_233500_NW.ply": [3, 0]}
    members, n = {}, 24
    for name, ids in tiles.items():
        xyz = _xyz(rng, n, (315500.0, 234500.0, 5.0)).astype("f8")
        members[name] = _ply_bytes({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                                    "scalar_Intensity": rng.uniform(0, 255, n).astype("f4"),
                                    "scalar_Label": _labels(rng, ids, n).astype("f4")})
    _zip(mirror / "dublin_city" / "dublin_city_ply.zip", members)
    # three_class (export ids): building 1 -> 0, vegetation 3 -> 1, ground 2 -> 2; undefined 0 ignored
    return {"train": _expect(n, {-1, 0, 2, 1}, {0, 1, 2, 3}),
            "test_area1": _expect(n, {0, 2}, {1, 2}),
            "test_area2": _expect(2 * n, {0, 2, 1, -1}, {0, 1, 2, 3})}


def sztaki_citymls(mirror: Path) -> Expected:
    """Six parts as text files with the registry's column spec (x y z label), sorted 4/1/1."""
    rng = np.random.default_rng(RNG_SEED + 7)
    parts = {"train/part1.txt": [1, 2], "train/part2.txt": [3], "train/part3.txt": [4, 5],
             "train/part4.txt": [6], "val/part5.txt": [7, 8], "test/part6.txt": [9, 1]}
    members, n = {}, 15
    for name, ids in parts.items():
        rows = np.column_stack([_xyz(rng, n, (0.0, 0.0, 100.0)), _labels(rng, ids, n)])
        members[name] = _ascii(rows, ["%.3f"] * 3 + ["%d"])
    _zip(mirror / "sztaki_citymls" / "sztaki_citymls_text.zip", members)
    # The native ids are unknown, so the class map is empty: every point is kept, as ignored.
    return {"train": _expect(4 * n, {-1}, {1, 2, 3, 4, 5, 6}),
            "val": _expect(n, {-1}, {7, 8}),
            "test": _expect(n, {-1}, {9, 1})}


BUILDERS: dict[str, Callable[[Path], Expected]] = {
    "dublin_city": dublin_city, "vaihingen": vaihingen, "oakland": oakland,
    "semanticposs": semanticposs, "rellis3d": rellis3d, "toronto3d": toronto3d,
    "sztaki_citymls": sztaki_citymls, "paris_carla3d": paris_carla3d,
}


def build_all(mirror: Path) -> dict[str, Expected]:
    """Every thesis dataset's archives under `mirror`; returns dataset -> split -> expectation."""
    return {name: build(mirror) for name, build in BUILDERS.items()}
