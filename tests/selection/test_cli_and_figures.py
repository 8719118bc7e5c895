"""`pcss rank` writes method -> {feature -> score}; the ranking figures are written atomically."""

from __future__ import annotations

import argparse

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss.cli import main
from pcss.errors import CloudFormatError, ConfigError
from pcss.report.ranking_figures import write_ranking_figures
from pcss.results.ranking import read_scores
from pcss.selection import load_subsets_config, score, select_features
from pcss.selection.cli import add_rank_parser


def parse(argv):
    parser = argparse.ArgumentParser(prog="pcss")
    add_rank_parser(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(argv)


@pytest.fixture
def feature_file(tmp_path, informative_table):
    table, y = informative_table(1500)
    path = tmp_path / "features.parquet"
    pq.write_table(table.append_column("label", pa.array(y, pa.int32())), path)
    return path, table, y


def test_rank_scores_every_column_but_the_label(tmp_path, feature_file):
    path, table, _ = feature_file
    out = tmp_path / "scores.json"
    args = parse(["rank", str(path), "--label", "label", "--method", "ig,chi2,relieff,rf",
                  "--out", str(out), "--seed", "1"])
    args.run(args)
    doc = read_scores(out)
    assert list(doc) == ["ig", "chi2", "relieff", "rf"]
    assert all(list(v) == table.column_names for v in doc.values())
    assert all(isinstance(s, float) for v in doc.values() for s in v.values())


def test_rank_named_features_and_labels_from_a_tile(tmp_path, feature_file):
    path, table, y = feature_file
    pq.write_table(pa.table({"class": pa.array(y, pa.int32())}), tmp_path / "cloud.parquet")
    out = tmp_path / "s.json"
    assert main(["rank", str(path), "--label", "class", "--labels-from", str(tmp_path / "cloud.parquet"),
                 "--method", "ig", "--features", "planarity_k100,linearity_k100", "--out", str(out)]) == 0
    doc = read_scores(out)
    expected = score(table, y, ["ig"], columns=["planarity_k100", "linearity_k100"])["ig"].scores
    assert doc == {"ig": expected}


def test_rank_bad_input_is_a_named_error(tmp_path, feature_file):
    path, _, _ = feature_file
    out = tmp_path / "s.json"
    with pytest.raises(CloudFormatError, match="no label column 'klass'"):
        run = parse(["rank", str(path), "--label", "klass", "--out", str(out)])
        run.run(run)
    with pytest.raises(ConfigError, match="unknown scorer"):
        run = parse(["rank", str(path), "--label", "label", "--method", "ig,mrmr", "--out", str(out)])
        run.run(run)
    assert main(["rank", str(tmp_path / "missing.parquet"), "--label", "label", "--out", str(out)]) == 2
    assert not out.exists()


def test_rank_uses_config_settings(tmp_path, feature_file):
    path, table, y = feature_file
    out = tmp_path / "s.json"
    assert main(["rank", str(path), "--label", "label", "--method", "relieff", "--out", str(out),
                 "--config", "synthetic_mls"]) == 0
    settings = load_subsets_config("synthetic_mls").scorers["relieff"]
    expected = score(table, y, ["relieff"], {"relieff": settings})["relieff"].scores
    assert read_scores(out)["relieff"] == pytest.approx(expected)


def test_ranking_figures(tmp_path):
    config = load_subsets_config("toronto3d")
    rng = np.random.default_rng(0)
    rankings = {m: dict(zip(config.feature_columns, rng.random(9))) for m in config.methods}
    selections = select_features(config, rankings)
    written = write_ranking_figures(rankings, {m: s.as_dict() for m, s in selections.items()},
                                    tmp_path / "fig", "toronto3d",
                                    suffix=config.column_suffix)
    names = sorted(p.name for p in (tmp_path / "fig").iterdir())
    assert names == sorted(f"toronto3d_{m}.{e}" for m in config.methods for e in ("png", "svg"))
    assert sorted(p.name for p in written) == names
    assert (tmp_path / "fig" / "toronto3d_ig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = (tmp_path / "fig" / "toronto3d_chi2.svg").read_text()
    assert "height difference" in svg or "height" in svg
