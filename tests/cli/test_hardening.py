"""Options and inputs that ended in tracebacks: each is now `pcss: error:` naming the option or
file (exit 2; argparse's own `pcss CMD: error: argument --X:` for a value refused as it is
parsed), with nothing written; or the command works."""

from __future__ import annotations

import re

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss import io
from pcss.cli import main

THREADS = "a number of threads from 1 to 1024"


def _fails(argv, capsys, words, out=None, prefix="pcss: error: "):
    """``pcss ARGV`` exits 2 with one error naming ``words`` (a regular expression), no traceback,
    and ``out`` not written."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert prefix in err and re.search(words, err) and "Traceback" not in err, err
    assert out is None or not out.exists()
    return err


def _usage_error(argv, capsys, words):
    """A value refused by argparse: exit 2, the option named in `pcss CMD: error: argument ...`."""
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert re.search(words, err), err


@pytest.fixture()
def empty_las(tmp_path):
    path = tmp_path / "empty.las"
    io.write(io.make_table({c: np.zeros(0) for c in "xyz"}), path)
    return path


@pytest.fixture(scope="module")
def classic_model(tmp_path_factory):
    """A five-tree forest at r1.5 on a 10 m x 10 m cloud of two classes, with LAS codes 2 / 6."""
    from pcss.classic.data import CHAPTER2_FEATURES
    from pcss.classic.jobs import train_cell
    from pcss.features import compute_features

    out = tmp_path_factory.mktemp("classic_model")
    rng = np.random.default_rng(1)
    xyz = np.column_stack([rng.random(500) * 10, rng.random(500) * 10, rng.random(500)])
    features = pa.table(compute_features(xyz, "r1.5", list(CHAPTER2_FEATURES), threads=1))
    tile = pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                     "class": rng.integers(0, 2, 500).astype(np.int32)})
    model = out / "rf.pcssmodel"
    train_cell([features], [tile], "r1.5", "rf", {"n_estimators": 5}, ["ground", "building"],
               model_path=model, sample=None, seed=0, las_codes=[2, 6])
    return model


@pytest.fixture()
def sparse_las(cloud, tmp_path):
    """The cloud and two far-away points, whose features are undefined at r1.5."""
    table = io.read(cloud)
    columns = {c: np.r_[table.column(c).to_numpy(), 100.0, 200.0] for c in "xy"}
    path = tmp_path / "sparse.las"
    io.write(io.make_table({**columns, "z": np.r_[table.column("z").to_numpy(), 0.0, 0.0]}), path)
    return path


# ---------------------------------------------------------------------------------------------
# pcss features


@pytest.mark.parametrize("suffix", [".las", ".parquet"])
def test_features_of_a_cloud_without_points(empty_las, tmp_path, capsys, suffix):
    out = tmp_path / f"features{suffix}"
    _fails(["features", str(empty_las), str(out), "--radii", "1"], capsys,
           re.escape(f"{empty_las}: the cloud has no points"), out)


@pytest.mark.parametrize("options, words", [
    (["--radii", "1e-300"], "--radii: neighbourhood radii must be at least 1e-06 m"),
    (["--radii", "inf"], "--radii: neighbourhood radii must be positive and finite"),
    (["--radii", "1", "-0.5"], "--radii: neighbourhood radii must be positive"),
    (["--knn", "99999999999999999999", "--max-dist", "1"], "--knn / --max-dist: .* <= 2147483647"),
    (["--min-count", "3000000000", "--max-dist", "1"], "--min-count / --max-dist: .* <= 2147483647"),
    (["--knn", "5", "--max-dist", "1e-300"], "--knn / --max-dist: neighbourhood radii must be at least"),
    (["--knn", "5", "--max-dist", "nan"], "--knn / --max-dist: neighbourhood radii must be positive"),
    (["--radii", "1", "--threads", "-2"], f"--threads: {THREADS}, got -2"),
    (["--radii", "1", "--threads", "0"], f"--threads: {THREADS}, got 0"),
    (["--radii", "1", "--threads", "99999999999999999999"], f"--threads: {THREADS}"),
    (["--radii", "1", "--features", "linearity", "planarity", "linearity"], "--features: linearity given more"),
])
def test_features_refuses_absurd_numbers(cloud, tmp_path, capsys, options, words):
    out = tmp_path / "features.parquet"
    _fails(["features", str(cloud), str(out), *options], capsys, words, out)


# ---------------------------------------------------------------------------------------------
# pcss predict (classic models)


def test_predict_on_a_cloud_without_points(classic_model, empty_las, tmp_path, capsys):
    out = tmp_path / "labelled.las"
    _fails(["predict", str(classic_model), str(empty_las), str(out)], capsys,
           re.escape(f"{empty_las}: the cloud has no points"), out)


@pytest.mark.parametrize("code, codes", [("300", "auto"), ("-7", "auto"), ("256", "index")])
def test_an_undefined_code_outside_the_las_classification(classic_model, sparse_las, tmp_path, capsys,
                                                           code, codes):
    out = tmp_path / "labelled.las"
    _fails(["predict", str(classic_model), str(sparse_las), str(out), "--fill", "none", "--undefined-code", code,
            "--codes", codes], capsys, f"--undefined-code: {code} does not fit a LAS classification", out)


def test_an_undefined_code_outside_a_class_column(classic_model, sparse_las, tmp_path, capsys):
    out = tmp_path / "labelled.parquet"
    _fails(["predict", str(classic_model), str(sparse_las), str(out), "--fill", "none",
            "--undefined-code", str(2 ** 31)], capsys, "--undefined-code: 2147483648 does not fit an int32", out)


def test_class_indices_in_a_las_file_with_no_point_to_fill_from(classic_model, cloud, tmp_path):
    """Metres per unit so large that no point has neighbours within 1.5 m: every point is
    unclassified, written as 255 (a class index's -1 does not fit a LAS classification)."""
    out = tmp_path / "labelled.las"
    assert main(["predict", str(classic_model), str(cloud), str(out), "--codes", "index", "--to-metres", "1000"]) == 0
    assert set(np.unique(io.read(out).column("class").to_numpy())) == {255}


@pytest.mark.parametrize("value", ["inf", "nan", "-1", "0", "abc"])
def test_predict_refuses_a_factor_that_is_not_a_length(classic_model, cloud, tmp_path, capsys, value):
    out = tmp_path / "labelled.las"
    _usage_error(["predict", str(classic_model), str(cloud), str(out), "--to-metres", value], capsys,
                 "argument --to-metres: (metres per coordinate unit must be positive and finite|not a number)")
    assert not out.exists()


def test_predict_refuses_coordinates_that_overflow_in_metres(classic_model, tmp_path, capsys):
    far = tmp_path / "far.parquet"
    io.write(io.make_table({"x": np.full(10, 1e305), "y": np.zeros(10), "z": np.zeros(10)}), far)
    out = tmp_path / "labelled.parquet"
    _fails(["predict", str(classic_model), str(far), str(out), "--to-metres", "1e6"], capsys,
           "--to-metres.*10 point\\(s\\) get coordinates in metres that are not finite", out)


@pytest.mark.parametrize("value", ["1e-300", "1e-7", "1e300", "2e6"])
def test_predict_refuses_a_factor_beyond_any_unit(classic_model, cloud, tmp_path, capsys, value):
    """Accepted before: every point alone in its neighbourhood (or all in one), none classified, exit 0."""
    out = tmp_path / "labelled.las"
    _usage_error(["predict", str(classic_model), str(cloud), str(out), "--to-metres", value], capsys,
                 f"argument --to-metres: metres per coordinate unit must be from 1e-06 to 1e\\+06, got {value}")
    assert not out.exists()


@pytest.mark.parametrize("column", ["", "  "])
def test_predict_refuses_an_empty_column_name(classic_model, cloud, tmp_path, capsys, column):
    out = tmp_path / "labelled.parquet"
    _fails(["predict", str(classic_model), str(cloud), str(out), "--column", column], capsys,
           "--column: a column name of 1 to 255 characters", out)


@pytest.mark.parametrize("threads", ["-2", "0"])
def test_predict_refuses_a_thread_count_below_one(classic_model, cloud, tmp_path, capsys, threads):
    out = tmp_path / "labelled.las"
    _fails(["predict", str(classic_model), str(cloud), str(out), "--threads", threads], capsys,
           f"--threads: {THREADS}, got {threads}", out)


# ---------------------------------------------------------------------------------------------
# pcss rank


@pytest.fixture()
def table(tmp_path):
    rng = np.random.default_rng(0)
    n = 400
    path = tmp_path / "features.parquet"
    pq.write_table(pa.table({"a": rng.random(n), "b": rng.random(n), "class": rng.integers(0, 3, n),
                             "reading": rng.random(n)}), path)
    return path


@pytest.mark.parametrize("options, words", [
    (["--features", "a,a"], "--features: a given more than once"),      # a KeyError traceback
    (["--features", "a,,b"], "--features: an empty item"),
    (["--method", "rf,rf"], "--method: rf given more than once"),        # scored twice
    (["--label", ""], "--label: a column name of 1 to 255 characters"),
    (["--ignore-class", "99999999999999999999"], r"--ignore-class: 99999999999999999999 does not fit the label "
                                                 r"column \(int64"),
    (["--method", "rf", "--jobs", "0"], f"--jobs: {THREADS}, got 0"),
    (["--method", "relieff", "--jobs", "-3"], f"--jobs: {THREADS}, got -3"),
    (["--method", "relieff", "--jobs", "99999999999999999999"], f"--jobs: {THREADS}"),
    (["--method", "rf", "--seed", "-1"], "--seed: a seed from 0 to 4294967295, got -1"),
    (["--method", "relieff", "--seed", str(2 ** 32)], "--seed: a seed from 0 to 4294967295"),
])
def test_rank_refuses_bad_counts_and_seeds(table, tmp_path, capsys, options, words):
    out = tmp_path / "scores.json"
    label = [] if "--label" in options else ["--label", "class"]
    _fails(["rank", str(table), *label, *options, "--out", str(out)], capsys, words, out)


def test_rank_quotes_nothing_of_a_config_that_is_not_yaml(table, tmp_path, capsys):
    """A password file given as --config: its contents stayed out of the message."""
    secret = tmp_path / "secret.yaml"
    secret.write_text("root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n")
    broken = tmp_path / "broken.yaml"
    broken.write_text("password: [hunter2\n")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe\x00secret")
    out = tmp_path / "scores.json"
    for config, words in ((secret, "expected a mapping of keys, got a text"),
                          (broken, "not valid YAML at line 2"), (binary, "not UTF-8 text")):
        err = _fails(["rank", str(table), "--label", "class", "--config", str(config), "--out", str(out)], capsys,
                     re.escape(f"pcss: error: {config}") + ".*" + words, out)
        rest = err.replace(str(config), "")
        assert "root" not in rest and "hunter2" not in rest and "secret" not in rest, err


def test_rank_refuses_a_label_of_many_distinct_values(table, tmp_path, capsys):
    """A measurement given as the label: one class per point. Refused before any scorer runs
    (ReliefF searches each pair of classes, the forest keeps a count per class in every node)."""
    out = tmp_path / "scores.json"
    _fails(["rank", str(table), "--label", "reading", "--features", "a,b", "--out", str(out)], capsys,
           re.escape(f"{table}: the label has 400 distinct values among the 400 usable points; scoring "
                     "takes at most 256 classes"), out)


def test_rank_refuses_a_seed_out_of_range_in_a_subsets_config(table, tmp_path, capsys):
    import yaml

    config = tmp_path / "subsets.yaml"
    config.write_text(yaml.safe_dump({"dataset": "mine", "features": ["planarity"],
                                      "subsets": {"all": ["geometric"]},
                                      "scorers": {"relieff": {"seed": -1}}}))
    out = tmp_path / "scores.json"
    _fails(["rank", str(table), "--label", "class", "--method", "relieff", "--config", str(config),
            "--out", str(out)], capsys, "scorers/relieff: seed must be a whole number from 0 to 4294967295", out)


# ---------------------------------------------------------------------------------------------
# pcss convert


def test_convert_refuses_a_spec_nested_past_the_bound(cloud, tmp_path, capsys):
    out = tmp_path / "out.las"
    _fails(["convert", str(cloud), str(out), "--spec", "[" * 10_000 + "]" * 10_000], capsys,
           "--spec: JSON nested 10000 levels deep", out)                # a RecursionError traceback


@pytest.mark.parametrize("offset", [["1e300", "0", "0"], ["0", "0", "1e10"], ["nan", "0", "0"]])
def test_convert_refuses_an_offset_beyond_the_bound(cloud, tmp_path, capsys, offset):
    """1e300 was accepted: every coordinate became -1e300, exit 0."""
    out = tmp_path / "out.las"
    _usage_error(["convert", str(cloud), str(out), "--offset", *offset], capsys,
                 "argument --offset: an offset from -1e\\+09 to 1e\\+09")
    assert not out.exists()


def test_convert_refuses_an_offset_that_makes_the_metadata_offset_too_large(cloud, tmp_path, capsys):
    shifted, out = tmp_path / "shifted.parquet", tmp_path / "out.parquet"
    assert main(["convert", str(cloud), str(shifted), "--offset", "8e8", "0", "0"]) == 0
    _fails(["convert", str(shifted), str(out), "--offset", "8e8", "0", "0"], capsys,
           re.escape(f"offset: [800000000.0, 0.0, 0.0] plus the offset [800000000.0, 0.0, 0.0] of {shifted}"), out)


def test_convert_never_writes_a_scans_labels_over_the_inputs_own(tmp_path, capsys):
    """A scan written into the sequence's labels/ gets its .label beside it: the input's truth."""
    scans, labels = tmp_path / "01" / "velodyne", tmp_path / "01" / "labels"
    scans.mkdir(parents=True)
    labels.mkdir()
    np.arange(40, dtype=np.float32).tofile(scans / "000000.bin")
    truth = np.arange(10, dtype=np.uint32) << 16 | 7
    truth.tofile(labels / "000000.label")
    out = labels / "000000.bin"
    _fails(["convert", str(scans / "000000.bin"), str(out)], capsys,
           re.escape(f"{labels / '000000.label'}: the output is the input"), out)
    assert np.array_equal(np.fromfile(labels / "000000.label", np.uint32), truth)


@pytest.mark.parametrize("spec", ['{"bogus": 1}', '{"columns": 5}'])
def test_convert_names_reader_options_the_reader_cannot_take(cloud, tmp_path, capsys, spec):
    out = tmp_path / "out.las"
    _fails(["convert", str(cloud), str(out), "--spec", spec], capsys,
           re.escape(f"--spec: reader options {spec} do not fit {cloud}"), out)


# ---------------------------------------------------------------------------------------------
# inputs that are not regular files, warnings


def _not_a_file(tmp_path, kind, name):
    import os

    (tmp_path / "odd").mkdir(exist_ok=True)
    path = tmp_path / "odd" / name
    os.mkfifo(path) if kind == "fifo" else path.mkdir()
    return path, "a named pipe \\(FIFO\\)" if kind == "fifo" else "a folder"


@pytest.mark.parametrize("kind", ["fifo", "folder"])
def test_an_input_that_is_not_a_regular_file_is_refused_before_it_is_opened(classic_model, cloud, table, tmp_path,
                                                                             capsys, no_hang, kind):
    """A named pipe as the model hung `pcss predict` for ever; each reader refuses it, naming it."""
    out = tmp_path / "out.parquet"
    for name, argv in [
        ("model.pcssmodel", lambda p: ["predict", p, cloud, out]),
        ("cloud.las", lambda p: ["predict", classic_model, p, out]),
        ("cloud.ply", lambda p: ["info", p]),
        ("cloud.parquet", lambda p: ["convert", p, out]),
        ("cloud.laz", lambda p: ["features", p, out, "--radii", "1"]),
        ("features.parquet", lambda p: ["rank", p, "--label", "class", "--out", out]),
        ("labels.parquet", lambda p: ["rank", table, "--label", "class", "--labels-from", p, "--out", out]),
        ("subsets.yaml", lambda p: ["rank", table, "--label", "class", "--config", p, "--out", out]),
    ]:
        path, what = _not_a_file(tmp_path, kind, name)
        _fails([str(a) for a in argv(path)], capsys, re.escape(f"pcss: error: {path}: is ") + what, out)


def test_a_sidecar_that_is_not_a_regular_file_is_refused(classic_model, cloud, tmp_path, capsys, no_hang):
    import shutil

    sidecar, what = _not_a_file(tmp_path, "fifo", "rf.json")
    model = sidecar.with_suffix(".pcssmodel")
    shutil.copy(classic_model, model)
    out = tmp_path / "out.parquet"
    _fails(["predict", str(model), str(cloud), str(out)], capsys, re.escape(f"pcss: error: {sidecar}: is ") + what, out)


def test_a_warning_is_one_line(tmp_path, capsys):
    """Python's default display: the file and line inside pcss, then the code line itself."""
    import laspy

    path = tmp_path / "foreign.las"
    io.write(io.make_table({c: np.arange(3.0) for c in "xyz"}), path)
    las = laspy.read(path)
    las.header.vlrs = [v for v in las.header.vlrs if v.user_id != "pcss"] + [
        laspy.VLR(user_id="pcss", record_id=1, description="another program", record_data=b"\0")]
    las.write(str(path))
    assert main(["info", str(path)]) == 0
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if "warning" in line.lower()]
    assert len(lines) == 1 and lines[0].startswith(f"pcss: warning: {path}: a VLR under pcss's user id"), err
    assert "UserWarning" not in err and ".py:" not in err, err
