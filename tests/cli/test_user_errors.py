"""Plain user mistakes on the command line: `pcss: error:` naming the option or file, exit 2,
nothing written (no traceback)."""

from __future__ import annotations

import re

import numpy as np
import pyarrow.parquet as pq
import pytest

from pcss import io
from pcss.cli import main




@pytest.mark.parametrize("options, words", [
    (["--radii", "-1"], "--radii: neighbourhood radii must be positive"),
    (["--radii", "0"], "--radii: neighbourhood radii must be positive"),
    (["--radii", "nan"], "--radii: neighbourhood radii must be positive"),
    (["--knn", "0", "--max-dist", "1"], "--knn / --max-dist: a knn neighbourhood needs a count >= 1"),
    (["--min-count", "0", "--max-dist", "1"], "--min-count / --max-dist: a min neighbourhood needs a count"),
    (["--knn", "5", "--max-dist", "-1"], "--knn / --max-dist: neighbourhood radii must be positive"),
    (["--radii", "1", "--features", "planarty"], "--features: unknown feature 'planarty'"),
    (["--radii", "1", "--features", "intensity"], "--features intensity: .*cloud.parquet has no intensity"),
])
def test_bad_feature_options(cloud, tmp_path, capsys, options, words):
    out = tmp_path / "out.parquet"
    assert main(["features", str(cloud), str(out), *options]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pcss: error: ") and re.search(words, err), err
    assert not out.exists() and "Traceback" not in err


def test_features_uses_the_clouds_intensity(cloud, tmp_path):
    table = io.read(cloud)
    table = table.append_column("intensity", io.read(cloud).column("z").cast("float32"))
    src = tmp_path / "with_intensity.parquet"
    io.write(table, src)
    out = tmp_path / "out.parquet"
    assert main(["features", str(src), str(out), "--radii", "1", "--features", "intensity", "planarity"]) == 0
    assert np.allclose(pq.read_table(out).column("intensity").to_numpy(), table.column("intensity").to_numpy())


@pytest.mark.parametrize("spec, words", [("{bad", "--spec: not valid JSON"), ("[1, 2]", "--spec: expected a JSON object")])
def test_bad_reader_spec(cloud, tmp_path, capsys, spec, words):
    out = tmp_path / "out.las"
    assert main(["convert", str(cloud), str(out), "--spec", spec]) == 2
    assert words in capsys.readouterr().err and not out.exists()


def test_an_output_that_cannot_be_written_names_it(cloud, tmp_path, capsys):
    folder = tmp_path / "folder.parquet"
    folder.mkdir()
    assert main(["convert", str(cloud), str(folder)]) == 2
    err = capsys.readouterr().err
    assert err == f"pcss: error: {folder}: the output is a folder, not a file\n", err


def test_rank_names_a_text_column_and_a_column_undefined_everywhere(tmp_path, capsys):
    import pyarrow as pa

    n = 300
    rng = np.random.default_rng(0)
    path = tmp_path / "f.parquet"
    pq.write_table(pa.table({"a": rng.random(n), "s": pa.array(["x"] * n), "empty": np.full(n, np.nan),
                             "class": rng.integers(0, 2, n)}), path)
    out = tmp_path / "s.json"
    assert main(["rank", str(path), "--label", "class", "--method", "ig", "--features", "a,s", "--out", str(out)]) == 2
    assert f"{path}: feature column 's' is not numeric" in capsys.readouterr().err
    assert main(["rank", str(path), "--label", "class", "--method", "ig", "--features", "a,empty",
                 "--out", str(out)]) == 2
    assert "column(s) ['empty'] are undefined (NaN or infinite) at every point" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("content", [b"\x80\x04\x95" + b"\x00" * 40, b"LASF" + bytes(range(200))])
def test_a_damaged_or_foreign_model_file_is_named(cloud, tmp_path, capsys, content):
    model = tmp_path / "model.pcssmodel"
    model.write_bytes(content)
    out = tmp_path / "labelled.parquet"
    assert main(["predict", str(model), str(cloud), str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"pcss: error: {model}: not a readable model file") and not out.exists(), err
