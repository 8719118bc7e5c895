"""pcss's own metadata is untrusted input (issue 24): what pcss writes into its files (the LAS
VLR, the PLY comments, the Parquet key ``pcss``) is checked when read back. A fault is
``pcss: error:`` naming the file and the key (exit 2), never a traceback, never a silently
wrong cloud; a LAS record of another program under pcss's user id is ignored with a warning."""

from __future__ import annotations

import copy
import json
import random

import laspy
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss import io
from pcss.cli import main
from pcss.errors import CloudFormatError, ConfigError

N = 40
VLR_MARK = "pcss columns"


# ----------------------------------------------------------------------------- tiny clouds

def tiny_table() -> pa.Table:
    rng = np.random.default_rng(7)
    return io.make_table(
        {"x": rng.random(N) * 4, "y": rng.random(N) * 4, "z": rng.random(N),
         "intensity": rng.integers(0, 500, N).astype(np.float32), "class": rng.integers(0, 3, N).astype(np.int32),
         "point_index": np.arange(N, dtype=np.int64)},
        {"dataset": "tiny", "unit": "m", "offset": [100.0, 200.0, 0.0], "class_names": ["a", "b", "c"],
         "ignore_class": -1})


@pytest.fixture(scope="module")
def clouds(tmp_path_factory):
    """The same tiny cloud written by pcss as LAS, LAZ, PLY and Parquet (the last two carry the
    ``las`` entry of the LAS they were read from, as a converted cloud does)."""
    folder = tmp_path_factory.mktemp("clouds")
    io.write(tiny_table(), folder / "cloud.las")
    io.write(tiny_table(), folder / "cloud.laz")
    from_las = io.read(folder / "cloud.las")
    io.write(from_las, folder / "cloud.ply")
    io.write(from_las, folder / "cloud.parquet")
    return folder


def las_record(path) -> dict:
    vlr = next(v for v in laspy.read(path).header.vlrs if v.user_id == "pcss")
    return json.loads(vlr.record_data_bytes())


def with_las_record(src, dst, raw: bytes, description: str = VLR_MARK) -> None:
    """``src`` with its pcss VLR's data (and description) replaced."""
    las = laspy.read(src)
    las.header.vlrs = [v for v in las.header.vlrs if v.user_id != "pcss"] + [
        laspy.VLR(user_id="pcss", record_id=1, description=description, record_data=raw)]
    las.write(str(dst))


def ply_comment(path, marker: str) -> str:
    head = path.read_bytes().partition(b"end_header\n")[0].decode("ascii")
    return next(line[len("comment " + marker):] for line in head.split("\n") if line.startswith("comment " + marker))


def with_ply_comment(src, dst, marker: str, text: bytes) -> None:
    """``src`` with the text of its header comment ``marker`` replaced."""
    head, sep, body = src.read_bytes().partition(b"end_header\n")
    prefix = b"comment " + marker.encode()
    lines = [prefix + text if line.startswith(prefix) else line for line in head.split(b"\n")]
    dst.write_bytes(b"\n".join(lines) + sep + body)


def parquet_key(path) -> dict:
    return json.loads(pq.read_schema(path).metadata[b"pcss"])


def with_parquet_key(src, dst, raw: bytes) -> None:
    table = pq.read_table(src)
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata, b"pcss": raw}), dst)


def run(argv, capsys) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_named_error(code, err, path, *words) -> None:
    assert code == 2, err
    assert err.startswith(f"pcss: error: {path}: "), err
    assert "Traceback" not in err and all(w in err for w in words), err


# ----------------------------------------------------------------------------- the probes' cases

@pytest.mark.parametrize("target", ["x", "z", "intensity", "gps_time", "return_number", "point_index",
                                    # laspy's own field names, a tile's column: their writer would fail
                                    "Z", "bit_fields", "synthetic", "user_data", "core"])
def test_a_las_record_that_puts_the_classification_in_another_columns_place(clouds, tmp_path, capsys, target):
    path = tmp_path / "mapped.las"
    with_las_record(clouds / "cloud.las", path, json.dumps({**las_record(clouds / "cloud.las"),
                                                            "classification": target}).encode())
    for argv in (["info", path], ["convert", path, tmp_path / "out.parquet"],
                 ["features", path, tmp_path / "f.parquet", "--radii", "1", "--threads", "1"]):
        assert_named_error(*run(argv, capsys)[::2], path, "pcss VLR", "classification", repr(target))
    assert not (tmp_path / "out.parquet").exists() and not (tmp_path / "f.parquet").exists()


@pytest.mark.parametrize("raw, words", [
    (b"[1, 2]", "expected a JSON object"), (b"not json", "not valid JSON"),
    (b"[" * 30000 + b"]" * 30000, "nested 30000 levels"), (b'"text"', "expected a JSON object"),
])
def test_ply_and_parquet_metadata_that_is_not_an_object(clouds, tmp_path, capsys, raw, words):
    ply, parquet = tmp_path / "bad.ply", tmp_path / "bad.parquet"
    with_ply_comment(clouds / "cloud.ply", ply, "pcss-metadata ", raw)
    with_parquet_key(clouds / "cloud.parquet", parquet, raw)
    for path, key in ((ply, "header comment 'pcss-metadata'"), (parquet, "schema key 'pcss'")):
        for argv in (["info", path], ["convert", path, tmp_path / "out.las"],
                     ["features", path, tmp_path / "f.parquet", "--radii", "1", "--threads", "1"]):
            assert_named_error(*run(argv, capsys)[::2], path, key, words)


@pytest.mark.parametrize("key, value, words", [
    ("offset", [1, 2], "offset must be 3 finite numbers"),
    ("offset", "0,0,0", "offset must be 3 finite numbers"),
    ("unit", "cm", "unit must be one of"),
    ("class_names", "abc", "class_names must be a list"),
    ("points", True, "points must be an integer"),
    ("las", [], "las must be a JSON object"),
    ("las.scales", [0, 0.001, 0.001], "las.scales must be 3 positive finite numbers"),
    ("las.creation_date", "yesterday", "las.creation_date must be a date"),
    ("las.point_format", 11, "las.point_format must be an integer in 0..10"),
    ("las.geotiff", {"34735": "%%%"}, "las.geotiff.34735 must be base64"),
])
def test_a_known_key_of_the_wrong_type_is_named(clouds, tmp_path, capsys, key, value, words):
    meta = parquet_key(clouds / "cloud.parquet")
    place, name = (meta["las"], key[4:]) if key.startswith("las.") else (meta, key)
    place[name] = value
    path = tmp_path / "bad.parquet"
    with_parquet_key(clouds / "cloud.parquet", path, json.dumps(meta).encode())
    assert_named_error(*run(["convert", path, tmp_path / "out.las"], capsys)[::2], path, words)


def test_a_non_finite_offset_is_refused(clouds, tmp_path, capsys):
    meta = {**parquet_key(clouds / "cloud.parquet"), "offset": [0.0, float("nan"), 0.0]}
    path = tmp_path / "nan.parquet"
    with_parquet_key(clouds / "cloud.parquet", path, json.dumps(meta).encode())
    assert_named_error(*run(["info", path], capsys)[::2], path, "offset must be 3 finite numbers")


@pytest.mark.parametrize("change, words", [
    (lambda t: t.replace("x:float64", "x:int8"), "does not hold its values"),
    (lambda t: t.replace("class:int32", "class:bool"), "does not hold its values"),
    (lambda t: t.replace("x:float64", "x:object"), "the dtype 'object'"),
    (lambda t: t + " ghost:float64", "'ghost', which is not a vertex property"),
    (lambda t: t + " x:float64", "lists 'x' twice"),
    (lambda t: t.replace("y:float64", ""), "does not list the vertex property ['y']"),
    (lambda t: t + " nocolon", "'nocolon' is not NAME:DTYPE"),
])
def test_ply_column_dtypes_that_would_change_values_are_refused(clouds, tmp_path, capsys, change, words):
    path = tmp_path / "cols.ply"
    with_ply_comment(clouds / "cloud.ply", path, "pcss-columns ",
                     change(ply_comment(clouds / "cloud.ply", "pcss-columns ")).encode())
    assert_named_error(*run(["info", path], capsys)[::2], path, "header comment 'pcss-columns'", words)


def test_a_ply_column_dtype_is_honoured_where_it_keeps_every_value(clouds, tmp_path):
    path = tmp_path / "wide.ply"
    text = ply_comment(clouds / "cloud.ply", "pcss-columns ")
    with_ply_comment(clouds / "cloud.ply", path, "pcss-columns ",
                     text.replace("point_index:int64", "point_index:float64").encode())
    table = io.read(path)
    assert table.schema.field("point_index").type == pa.float64()
    assert np.array_equal(table.column("point_index").to_numpy(), np.arange(N))
    with_ply_comment(clouds / "cloud.ply", path, "pcss-columns ",
                     text.replace("x:float64", "x:int64").encode())
    with pytest.raises(CloudFormatError, match="gives 'x' the dtype int64, which does not hold its values"):
        io.read(path)


def test_a_pcss_comment_given_twice_is_refused(clouds, tmp_path, capsys):
    data = (clouds / "cloud.ply").read_bytes()
    path = tmp_path / "twice.ply"
    path.write_bytes(data.replace(b"comment pcss-metadata ", b'comment pcss-metadata {"unit": "m"}\ncomment pcss-metadata ', 1))
    assert_named_error(*run(["info", path], capsys)[::2], path, "'pcss-metadata': appears 2 times")


# ----------------------------------------------------------------------------- LAS: whose record?

def test_a_record_of_another_program_under_pcss_user_id_reads_as_a_plain_las(clouds, tmp_path):
    """Another program's record (its own description), even one shaped like pcss's, is ignored:
    the file reads as the same LAS without any pcss record."""
    plain, foreign = tmp_path / "plain.las", tmp_path / "foreign.las"
    las = laspy.read(clouds / "cloud.las")
    las.header.vlrs = [v for v in las.header.vlrs if v.user_id != "pcss"]
    las.write(str(plain))
    for raw in (b"\x00\x01binary", json.dumps({"classification": "x"}).encode()):
        with_las_record(plain, foreign, raw, description="PointCloudSegmentationSuite")
        with pytest.warns(UserWarning, match="not pcss's metadata: ignored"):
            table = io.read(foreign)
        expected = io.read(plain)
        assert table.column_names == expected.column_names and "label" in table.column_names
        assert table.replace_schema_metadata(None).equals(expected.replace_schema_metadata(None))


@pytest.mark.parametrize("raw, words", [
    (b"\x00\x01binary", "not valid JSON"), (b"[]", "expected a JSON object"),
    (b'{"metadata": {}}', "classification required"),
    (b'{"classification": "class", "mapping": {"x": "y"}}', "must hold the keys"),
    (b'{"classification": "class", "metadata": {"offset": [1, 2, 3, 4]}}', "metadata.offset must be 3"),
    (b'{"classification": ""}', "classification must be null or a column name"),
])
def test_a_record_marked_as_pcss_but_invalid_is_an_error(clouds, tmp_path, capsys, raw, words):
    path = tmp_path / "marked.las"
    with_las_record(clouds / "cloud.las", path, raw)
    assert_named_error(*run(["info", path], capsys)[::2], path, "pcss VLR (user id 'pcss', record 1)", words)


def test_the_classification_is_a_label_column_or_a_name_of_no_canonical_meaning(clouds, tmp_path):
    """What the reader accepts (``label``, ``class``, another name) and the writer writes; the
    writer refuses what its reader would refuse, and writes nothing."""
    for target in ("label", "prediction"):
        path = tmp_path / f"{target}.las"
        with_las_record(clouds / "cloud.las", path, json.dumps({"classification": target}).encode())
        table = io.read(path)
        assert np.array_equal(table.column(target).to_numpy(), tiny_table().column("class").to_numpy())
    with pytest.raises(CloudFormatError, match="classification column names 'intensity'"):
        io.write(tiny_table(), tmp_path / "c.las", classification="intensity")
    assert not (tmp_path / "c.las").exists()


def test_convert_records_only_a_known_unit(clouds, tmp_path, capsys):
    code, _, err = run(["convert", clouds / "cloud.parquet", tmp_path / "o.parquet", "--unit", "furlong"], capsys)
    assert code == 2 and err.startswith("pcss: error: unit 'furlong' is not a known unit"), err
    assert run(["convert", clouds / "cloud.parquet", tmp_path / "o.parquet", "--unit", "Foot"], capsys)[0] == 0
    assert io.metadata(io.read(tmp_path / "o.parquet"))["unit"] == "foot"
    with pytest.raises(ConfigError):
        io.read(clouds / "cloud.parquet", unit="cm")


# ----------------------------------------------------------------------------- the second probe's cases

def _parquet_with(tmp_path, name, columns=None, meta_change=None):
    """The tiny cloud as Parquet, with extra ``columns`` and its metadata changed in place."""
    table = tiny_table()
    for column, values in (columns or {}).items():
        table = table.append_column(column, pa.array(values))
    path = tmp_path / name
    meta = json.loads(table.schema.metadata[b"pcss"])
    if meta_change:
        meta_change(meta)
    pq.write_table(table.replace_schema_metadata({b"pcss": json.dumps(meta).encode()}), path)
    return path


@pytest.mark.parametrize("las", [
    {"scales": [1e300] * 3, "offsets": [0.0, 0.0, 0.0]},           # every coordinate stored as 0
    {"scales": [1e300] * 3, "offsets": [1e300, 1e300, 0.0]},
    {"scales": [10.0] * 3, "offsets": [0.0, 0.0, 0.0]},             # coarser than LAS's coarsest step
])
def test_las_scales_of_the_metadata_that_cannot_hold_the_cloud_are_not_used(tmp_path, capsys, las):
    """Like too fine ones (whose coordinates do not fit 32 bits): the writer picks its own."""
    path = _parquet_with(tmp_path, "coarse.parquet", meta_change=lambda meta: meta.update(las=las))
    out = tmp_path / "out.las"
    code, _, err = run(["convert", path, out], capsys)
    assert code == 0, err
    for axis in "xyz":
        assert np.allclose(io.read(out).column(axis).to_numpy(), tiny_table().column(axis).to_numpy(), atol=1e-3)


def test_an_offset_beyond_the_bound_is_refused_naming_the_key(tmp_path, capsys):
    """An offset pcss adds back to the coordinates (pcss predict): at 1e300 every point is one."""
    path = _parquet_with(tmp_path, "far.parquet", meta_change=lambda meta: meta.update(offset=[1e300, 1e300, 0.0]))
    for argv in (["info", path], ["convert", path, tmp_path / "out.las"]):
        assert_named_error(*run(argv, capsys)[::2], path, "offset must be 3 finite numbers of at most 1e+09")


@pytest.mark.parametrize("name", ["X", "Y", "Z", "classification", "point_source_id", "user_data", "bit_fields",
                                  "classification_flags", "synthetic", "withheld", "key_point", "overlap",
                                  "scan_direction_flag", "edge_of_flight_line", "scanner_channel"])
def test_a_column_under_a_name_of_a_las_field_is_refused_naming_it(tmp_path, capsys, name):
    """laspy failed inside (field occurs more than once, left_shift): a traceback."""
    path = _parquet_with(tmp_path, "named.parquet", {name: np.zeros(N, np.uint8)})
    out = tmp_path / "out.las"
    assert_named_error(*run(["convert", path, out], capsys)[::2], out, f"column {name!r} cannot be written to LAS")
    assert not out.exists()


def test_a_column_with_an_empty_name_is_refused_where_it_is_read(tmp_path, capsys):
    path = _parquet_with(tmp_path, "blank.parquet", {"": np.zeros(N)})
    for argv in (["info", path], ["convert", path, tmp_path / "out.las"], ["convert", path, tmp_path / "out.ply"]):
        assert_named_error(*run(argv, capsys)[::2], path, "has an empty name")


@pytest.mark.parametrize("name", ["ünï", "tab\there", "bell\a"])
def test_a_ply_property_name_that_is_not_printable_ascii_is_refused_naming_it(tmp_path, capsys, name):
    path = _parquet_with(tmp_path, "odd.parquet", {name: np.zeros(N)})
    out = tmp_path / "out.ply"
    assert_named_error(*run(["convert", path, out], capsys)[::2], out, "printable ASCII", repr(name))
    assert not out.exists()
    assert run(["convert", path, tmp_path / "out.las"], capsys)[0] == 0   # LAS stores such a name


@pytest.mark.parametrize("head, body", [
    (b"format ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\n",
     b"1 2 3\n"),
    (b"format binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
     b"element face 1000000000000\nproperty list uchar int vertex_indices\n", np.zeros(9, "<f4").tobytes() + b"\0"),
])
def test_a_ply_header_that_counts_more_rows_than_the_file_holds_is_refused(tmp_path, capsys, head, body):
    """plyfile allocated the rows from the count before reading them: a MemoryError traceback."""
    path = tmp_path / "lying.ply"
    path.write_bytes(b"ply\n" + head + b"end_header\n" + body)
    for argv in (["info", path], ["convert", path, tmp_path / "out.las"]):
        assert_named_error(*run(argv, capsys)[::2], path, "not a readable PLY file", "1000000000000")


# ----------------------------------------------------------------------------- other pcss documents

def test_a_feature_manifest_and_a_completeness_record_are_checked(tmp_path):
    from pcss.features.sets import check_record, read_feature_manifest

    manifest = tmp_path / "manifest.json"
    for text in ("[" * 5000 + "]" * 5000, '{"tiles": 5}', '{"tiles": [{"tile": 1, "features": 2}]}'):
        manifest.write_text(text)
        with pytest.raises(CloudFormatError, match="manifest.json"):
            read_feature_manifest(manifest)
    record = {"complete": True, "version": 1, "tile": ["t.parquet"], "spec": "r1", "features": [], "columns": []}
    with pytest.raises(CloudFormatError, match=r"completeness\.tile must be a JSON object"):
        check_record("f.parquet", record, "t.parquet", tile_rows=3, table_rows=3)


def test_a_predictions_file_with_metadata_that_is_not_an_object_is_named(tmp_path):
    from pcss.results.predictions import read_predictions

    path = tmp_path / "p.parquet"
    for raw in (b"[1]", b"{" * 100 + b"}" * 100, b'{"format": "pcss-core-predictions", "class_names": "ab"}'):
        pq.write_table(pa.table({"predicted": pa.array([1, 2], pa.int16())}).replace_schema_metadata({b"pcss": raw}),
                       path)
        with pytest.raises(CloudFormatError, match="p.parquet: metadata"):
            read_predictions(path)


# ----------------------------------------------------------------------------- random mutations

# Values that no known key may hold, or that would not change the cloud where they are allowed.
VALUES = [None, True, 0, -1, 2.5, float("nan"), float("inf"), "", "m", "x" * 300, [], [1, 2], [1, "2", 3],
          [0, 0, 0], [0.0, -1.0, 0.0], ["a"], {}, {"a": 1}, [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]
# Targets of the LAS classification that would put it in another column's place (or are no name).
TARGETS = ["x", "y", "z", "intensity", "gps_time", "return_number", "scan_angle", "red", "instance", "frame",
           "point_index", "", 5, True, [], {"class": 1}, "q" * 300]
DTYPES = ["int8", "uint8", "int16", "uint16", "int32", "int64", "uint64", "float16", "float32", "float64",
          "bool", "bool_", "object", "str", "datetime64[ns]", "complex128", "foo", ""]


def key_paths(doc: dict, prefix=()) -> list[tuple]:
    paths = []
    for key, value in doc.items():
        paths.append((*prefix, key))
        if isinstance(value, dict):
            paths += key_paths(value, (*prefix, key))
    return paths


def mutated_document(rng: random.Random, doc: dict, targets: bool) -> tuple[str, bytes]:
    """(what was done, the bytes) for one random mutation of the JSON document ``doc``."""
    doc = copy.deepcopy(doc)
    kind = rng.choice(["value"] * 6 + ["delete", "add", "whole", "text", "deep"] + ["target"] * (3 * targets))
    path = rng.choice(key_paths(doc))
    *parents, last = path
    place = doc
    for key in parents:
        place = place[key]
    if kind == "value":   # the classification's own values (null, another name) rename the column
        place[last] = rng.choice(TARGETS if targets and path == ("classification",) else VALUES)
    elif kind == "target":
        doc["classification"] = rng.choice(TARGETS)
    elif kind == "delete":
        del place[last]
    elif kind == "add":
        place[f"extra_{rng.randrange(100)}"] = rng.choice(VALUES)
    elif kind == "whole":
        doc = rng.choice([[], [doc], 1, "text", None, True, [1, 2, 3]])
    if kind == "text":
        text = json.dumps(doc).encode()
        raw = rng.choice([text[:rng.randrange(1, len(text))], b"\xff\xfe" + text, text.replace(b'"', b"'"),
                          b"{" + text])
    elif kind == "deep":
        depth = rng.choice([33, 200, 30000])
        raw = b"[" * depth + b"]" * depth
    else:
        raw = json.dumps(doc).encode()
    return f"{kind} {'.'.join(map(str, path))}: {raw[:80]!r}", raw


def mutated_columns(rng: random.Random, text: str) -> tuple[str, bytes]:
    items = text.split()
    i = rng.randrange(len(items))
    name = items[i].rpartition(":")[0]
    kind = rng.choice(["dtype"] * 4 + ["drop", "twice", "rename", "garbage", "empty"])
    if kind == "dtype":
        items[i] = f"{name}:{rng.choice(DTYPES)}"
    elif kind == "drop":
        del items[i]
    elif kind == "twice":
        items.append(items[i])
    elif kind == "rename":
        items[i] = f"ghost_{i}:float64"
    elif kind == "garbage":
        items.insert(i, rng.choice(["nocolon", ":int8", "a:b:c", "x:"]))
    else:
        items = []
    return f"{kind} {name}: {' '.join(items)[:80]!r}", " ".join(items).encode()


def same_cloud(a: pa.Table, b: pa.Table) -> bool:
    """The same columns and values: coordinates to a nanometre (a LAS written with other
    offsets holds the same points on the same grid), everything else exactly."""
    if sorted(a.column_names) != sorted(b.column_names) or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x, y = (np.asarray(t.column(name).to_numpy(), np.float64) for t in (a, b))
        close = np.allclose(x, y, rtol=0, atol=1e-9) if name in "xyz" else np.array_equal(x, y, equal_nan=True)
        if not close:
            return False
    return True


def info_listing(stdout: str, path) -> list[str]:
    """What `pcss info` says of the points: the count, the column names, the labels (not the
    metadata, nor the dtypes of non-canonical columns: ``pcss-columns`` may widen them)."""
    lines = stdout.split("\n{")[0].replace(str(path), "<cloud>").split("\n")
    return [line if line.startswith("  labels") else line.rsplit(": ", 1)[0] for line in lines]


class Commands:
    """The commands run on each mutated file, and what they gave on the unmutated one."""

    def __init__(self, source, work, capsys):
        self.work, self.capsys = work, capsys
        self.output = work / ("out.parquet" if source.suffix in (".las", ".laz") else "out.las")
        self.expected = self.results(source)
        assert self.expected["info"] is not None and self.expected["convert"] is not None

    def results(self, path, features=True) -> dict:
        features_out = self.work / "features.parquet"
        outs = {"info": None, "convert": self.output, "features": features_out if features else None}
        argvs = {"info": ["info", path], "convert": ["convert", path, self.output],
                 "features": ["features", path, features_out, "--radii", "1", "--threads", "1"]}
        found = {}
        for name, argv in argvs.items():
            if name == "features" and not features:
                continue
            for out in (self.output, features_out):
                out.unlink(missing_ok=True)
            code, stdout, err = run(argv, self.capsys)
            if code != 0:
                assert_named_error(code, err, path)
                found[name] = None
            elif name == "info":
                found[name] = info_listing(stdout, path)
            else:
                found[name] = pq.read_table(outs[name]) if outs[name].suffix == ".parquet" else io.read(outs[name])
        return found

    def check(self, path, what: str, features: bool) -> None:
        """Each command that succeeds on ``path`` gives what it gave on the unmutated file."""
        for name, result in self.results(path, features).items():
            if result is not None:
                expected = self.expected[name]
                same = result == expected if name == "info" else same_cloud(result, expected)
                assert same, f"{path.name}, {what}: `pcss {name}` read another cloud"


@pytest.mark.parametrize("fmt, cases", [("las", 70), ("laz", 25), ("ply", 90), ("parquet", 90)])
def test_random_mutations_are_read_as_written_or_named(clouds, tmp_path, capsys, fmt, cases):
    """Seeded random mutations of the metadata pcss wrote (types, lengths, depth, mapping
    targets, non-JSON, lists for objects): every command reads the unmutated cloud or fails with
    `pcss: error:` naming the file; none raises. Features run on every third case (the slowest)."""
    source = clouds / f"cloud.{fmt}"
    commands = Commands(source, tmp_path, capsys)
    rng = random.Random(f"issue 24 {fmt}")
    path = tmp_path / f"mutated.{fmt}"
    for case in range(cases):
        what, raw = mutate(rng, fmt, source)
        write_mutated(fmt, source, path, raw, what)
        try:
            commands.check(path, what, features=case % 3 == 0)
        except AssertionError:
            raise
        except Exception as exc:   # a traceback: the failure this test exists for
            pytest.fail(f"{path.name}, {what}: {exc!r}")


def mutate(rng: random.Random, fmt: str, source) -> tuple[str, bytes]:
    if fmt in ("las", "laz"):
        return mutated_document(rng, las_record(source), targets=True)
    if fmt == "ply" and rng.random() < 0.35:
        what, raw = mutated_columns(rng, ply_comment(source, "pcss-columns "))
        return "columns " + what, raw
    doc = json.loads(ply_comment(source, "pcss-metadata ")) if fmt == "ply" else parquet_key(source)
    return mutated_document(rng, doc, targets=False)


def write_mutated(fmt: str, source, path, raw: bytes, what: str) -> None:
    if fmt in ("las", "laz"):
        with_las_record(source, path, raw)
    elif fmt == "parquet":
        with_parquet_key(source, path, raw)
    else:   # a PLY header line cannot hold a line break
        marker = "pcss-columns " if what.startswith("columns") else "pcss-metadata "
        with_ply_comment(source, path, marker, raw.replace(b"\n", b" ").replace(b"\r", b" "))
