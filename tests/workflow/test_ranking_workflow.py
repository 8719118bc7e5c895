"""The ranking stage through the real rules: the Oakland sample (its demo subsets config) from
raw file to scores, selections, subsets JSON, Figures 4.2-4.4-style charts and subset tables,
in a temporary working directory; and the start-up checks of the run config's ranking section."""

from __future__ import annotations

import copy
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from pcss.workflow import validate_config
from pcss.errors import ConfigError
from pcss.results.ranking import read_scores, read_selections
from pcss.selection import load_subsets_config
from pcss.selection.stage import ranking_plans

REPO_ROOT = Path(__file__).resolve().parents[2]

SNAKEMAKE = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "--cores", "2"]
NBHD = "k100-d0.5"
SPLITS = ("train", "test")


def _run(workdir: Path, configfile: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.run(SNAKEMAKE + ["--directory", str(workdir), "--configfile", str(configfile), *args],
                          env=env, capture_output=True, text=True, timeout=600)


def _config(subsets: Path) -> dict:
    return {
        "datasets": {"oakland_sample": {}},
        "features": {"oakland_sample": [NBHD]},
        "threads": {"features": 1},   # two single-threaded feature jobs at a time on --cores 2
        "ranking": {"threads": 2, "datasets": {
            "oakland_sample": {"subsets": str(subsets), "score_on": ["train"], "materialise": list(SPLITS)}}},
    }


@pytest.fixture(scope="module")
def run(tmp_path_factory, shared_data):
    root = tmp_path_factory.mktemp("ranking")
    subsets = root / "oakland_sample.yaml"   # the demo's subsets config, copied so a test can edit it
    shutil.copy(REPO_ROOT / "src" / "pcss" / "data" / "subsets" / "oakland_sample.yaml", subsets)
    configfile = root / "config.yaml"
    configfile.write_text(yaml.safe_dump(_config(subsets)))
    work = root / "work"
    result = _run(work, configfile)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    return {"work": work, "config": configfile, "subsets": subsets}


def _ranking(run) -> Path:
    return run["work"] / "results" / "ranking" / "oakland_sample" / NBHD


def _json(path: Path):
    return json.loads(path.read_text())


@pytest.mark.slow
def test_scores_cover_every_scorer_and_feature_on_the_core_points(run):
    config = load_subsets_config(run["subsets"])
    scores = read_scores(_ranking(run) / "scores.json")
    assert list(scores) == ["ig", "chi2", "relieff"]
    for method, values in scores.items():
        assert set(values) == set(config.feature_columns), method
        assert all(np.isfinite(v) for v in values.values())
        assert max(values.values()) > 0
    record = _json(_ranking(run) / "scoring.json")
    # The train side of the sample (y >= 135 m): 50,303 points, each the core point of one tile.
    assert record["core_points"] == record["read_points"] == 50_303
    assert record["rows"] > record["core_points"]   # the buffers were read and left out
    for summary in record["methods"].values():
        assert summary["points"] + summary["undefined"] + summary["ignored"] == 50_303
        assert summary["ignored"] > 0 and summary["points"] > 40_000


@pytest.mark.slow
def test_selections_follow_the_config_and_subsets_resolve_to_columns(run):
    config = load_subsets_config(run["subsets"])
    scores = read_scores(_ranking(run) / "scores.json")
    selection = read_selections(_ranking(run) / "selection.json")
    assert set(selection) == set(config.selection)
    for method, sel in selection.items():
        ranked = sorted(scores[method], key=lambda f: (-scores[method][f], f))
        assert [n for n, _ in sel["ranked"]] == ranked
        assert sel["selected"] == ranked[:len(sel["selected"])]      # the best ones, in order
        kept, dropped = scores[method][sel["selected"][-1]], scores[method][ranked[len(sel["selected"])]]
        assert dropped <= sel["threshold"] <= kept
    assert len(selection["chi2"]["selected"]) == 3                  # top_k, k = 3
    assert 3 <= len(selection["ig"]["selected"]) <= 7              # largest_gap in [3, 7]

    doc = _json(_ranking(run) / "subsets.json")
    assert doc["dataset"] == "oakland_sample" and doc["neighbourhood"] == NBHD
    subsets = doc["subsets"]
    assert list(subsets) == ["O1", "O2", "O3", "O4", "O5", "O6"]
    xyz = ["x", "y", "z"]
    in_order = lambda cols: [c for c in config.feature_columns if c in cols]  # noqa: E731
    assert subsets["O1"]["columns"] == xyz
    assert subsets["O2"]["columns"] == xyz + list(config.feature_columns)
    for name, method in (("O3", "ig"), ("O4", "chi2"), ("O5", "relieff")):
        assert subsets[name]["columns"] == xyz + in_order(selection[method]["selected"]), name
    ig_best = [n for n, _ in selection["ig"]["ranked"][:2]]
    assert subsets["O6"]["columns"] == xyz + in_order(ig_best + ["height_difference_k100"])
    assert doc["scoring"]["ig"]["points"] > 40_000


@pytest.mark.slow
def test_one_figure_per_scorer(run):
    for method in ("ig", "chi2", "relieff"):
        png = _ranking(run) / "figures" / f"oakland_sample_{method}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.stat().st_size > 10_000
        assert png.with_suffix(".svg").stat().st_size > 0


@pytest.mark.slow
def test_subset_tables_are_row_aligned_with_the_tiles(run):
    work = run["work"]
    subsets = _json(_ranking(run) / "subsets.json")["subsets"]
    for split in SPLITS:
        tiles = sorted((work / "results" / "tiles" / "oakland_sample" / split).glob("*.parquet"))
        assert tiles
        for name, subset in subsets.items():
            folder = work / "results" / "subsets" / "oakland_sample" / split / name
            manifest = _json(folder / "manifest.json")
            assert manifest["columns"] == subset["columns"] and manifest["split"] == split
            assert [Path(t["tile"]).name for t in manifest["tiles"]] == [t.name for t in tiles]
            assert sorted(p.name for p in folder.glob("*.parquet")) == [t.name for t in tiles]
            for entry, tile_path in zip(manifest["tiles"], tiles):
                table = pq.read_table(work / entry["table"])
                tile = pq.read_table(tile_path)
                assert table.column_names == subset["columns"] + ["class", "core"]
                assert table.num_rows == tile.num_rows == entry["points"]
                for column in ("x", "y", "z", "class", "core"):
                    assert table.column(column).equals(tile.column(column)), (name, column)
                if name == "O2":   # every feature, NaN exactly where the feature table has it
                    feats = pq.read_table(work / entry["features"])
                    for column in subset["feature_columns"]:
                        np.testing.assert_array_equal(table.column(column).to_numpy(),
                                                      feats.column(column).to_numpy())
                    buffer = ~tile.column("core").to_numpy().astype(bool)
                    assert np.isnan(table.column("planarity_k100").to_numpy()[buffer]).all()
        total = sum(pq.read_metadata(t).num_rows for t in tiles)
        assert _json(work / "results" / "subsets" / "oakland_sample" / split / "O1" / "manifest.json")[
            "points"] == total


@pytest.mark.slow
def test_a_changed_selection_rewrites_only_the_subsets_it_changes(run):
    work, ranking = run["work"], _ranking(run)
    assert "Nothing to be done" in (lambda r: r.stdout + r.stderr)(_run(work, run["config"], "-n"))
    subsets_root = work / "results" / "subsets" / "oakland_sample"
    before = {p: p.stat().st_mtime_ns for p in subsets_root.glob("*/*/manifest.json")}
    scores_mtime = (ranking / "scores.json").stat().st_mtime_ns
    document = yaml.safe_load(run["subsets"].read_text())
    document["selection"]["chi2"] = {"mode": "top_k", "k": 4}   # only O4 = [xyz, chi2] changes
    run["subsets"].write_text(yaml.safe_dump(document, sort_keys=False))
    result = _run(work, run["config"])
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    changed = {p.parent.name for p, t in before.items() if p.stat().st_mtime_ns != t}
    assert changed == {"O4"}
    assert (ranking / "scores.json").stat().st_mtime_ns == scores_mtime   # not scored again
    o4 = _json(subsets_root / "test" / "O4" / "manifest.json")
    assert len(o4["columns"]) == 3 + 4
    assert len(read_selections(ranking / "selection.json")["chi2"]["selected"]) == 4


# --- start-up checks (no workflow run) ---------------------------------------------------------


@pytest.fixture
def demo_config():
    document = yaml.safe_load((REPO_ROOT / "config" / "config.yaml").read_text())
    return validate_config(document, "demo")


def test_the_demo_plans_rank_the_street_and_the_oakland_sample(demo_config):
    plans = ranking_plans(demo_config)
    assert set(plans) == {"synthetic_mls", "oakland_sample"}
    assert plans["oakland_sample"].neighbourhood == NBHD
    assert plans["oakland_sample"].materialise == ("train", "test")
    assert plans["synthetic_mls"].methods == ("ig", "chi2", "relieff", "rf")
    assert plans["oakland_sample"].seed == demo_config["seed"]


def _bad(config, change):
    config = copy.deepcopy(config)
    change(config)
    return config


@pytest.mark.parametrize("change, message", [
    (lambda c: c["ranking"]["datasets"].update(vaihingen={}), "vaihingen.*not among the run's datasets"),
    (lambda c: c["ranking"]["datasets"]["oakland_sample"].update(subsets="synthetic_mls"),
     "subsets config of 'synthetic_mls', not of 'oakland_sample'"),
    (lambda c: c["ranking"]["datasets"]["oakland_sample"].update(neighbourhood="k50-d0.5"),
     "neighbourhood: 'k50-d0.5'"),
    (lambda c: c["features"].update(oakland_sample=["r0.5-1"]), "k100-d0.5' is not among features/oakland_sample"),
    (lambda c: c["ranking"]["datasets"]["oakland_sample"].update(score_on=["training"]),
     r"score_on: split\(s\) \['training'\]"),
    (lambda c: c["ranking"]["datasets"]["oakland_sample"].update(materialise=["val"]), r"materialise: split\(s\) \['val'\]"),
    (lambda c: c.update(feature_names=["planarity", "linearity"]), "does not write for k100-d0.5"),
    (lambda c: c["ranking"]["datasets"]["oakland_sample"].update(subsets="no_such_config"), "does not exist"),
])
def test_ranking_section_mistakes_stop_at_start_up_naming_the_key(demo_config, change, message):
    with pytest.raises(ConfigError, match=message):
        ranking_plans(_bad(demo_config, change), "demo")


def test_ranking_schema_rejects_unknown_keys():
    document = yaml.safe_load((REPO_ROOT / "config" / "config.yaml").read_text())
    document["ranking"]["datasets"]["oakland_sample"]["score_of"] = ["train"]
    with pytest.raises(ConfigError, match="score_of"):
        validate_config(document, "demo")


# --- reading the scored points (no workflow run) -----------------------------------------------


def _feature_set(folder: Path, sizes=(300, 200)) -> Path:
    """Tiles with a core flag and row-aligned feature tables (NaN on the buffer), and their manifest."""
    import pyarrow as pa

    from pcss.features.sets import completeness_record, with_record

    pairs = []
    for i, n in enumerate(sizes):
        rng = np.random.default_rng(i)
        core = (rng.random(n) < 0.7).astype(np.uint8)
        cls = rng.integers(0, 3, n).astype(np.int32)
        feature = np.where(core == 1, cls + rng.normal(0, 0.1, n), np.nan).astype(np.float32)
        tile, feats = folder / f"tile_{i}.parquet", folder / f"feat_{i}.parquet"
        tile_table = pa.table({"x": rng.random(n), "class": cls, "core": core})
        pq.write_table(tile_table, tile)
        table = pa.table({"planarity_k100": feature, "index": np.arange(n, dtype=np.float32)})
        record = completeness_record(tile_table, tile, "k100-d0.5", ["planarity"], table.column_names)
        pq.write_table(with_record(table, record), feats)   # as the features job writes them
        pairs.append({"tile": str(tile), "features": str(feats)})
    manifest = folder / "manifest.json"
    manifest.write_text(json.dumps({"tiles": pairs}))
    return manifest


def test_only_core_points_are_scored_and_a_sample_is_seeded(tmp_path):
    from pcss.selection.stage import read_core_points, score_feature_sets

    manifest = _feature_set(tmp_path)
    cores = [pq.read_table(tmp_path / f"tile_{i}.parquet").column("core").to_numpy().astype(bool) for i in (0, 1)]
    table, classes, info = read_core_points([manifest], ["planarity_k100", "index"])
    assert table.num_rows == len(classes) == info["core_points"] == sum(c.sum() for c in cores)
    assert info["rows"] == 500 and info["tiles"] == 2
    assert np.isfinite(table.column("planarity_k100").to_numpy()).all()   # no buffer row came in
    expected = np.concatenate([np.flatnonzero(c) for c in cores]).astype(np.float32)
    np.testing.assert_array_equal(table.column("index").to_numpy(), expected)

    a = read_core_points([manifest], ["index"], max_points=50, seed=3)
    b = read_core_points([manifest], ["index"], max_points=50, seed=3)
    assert a[0].num_rows == 50 and a[0].equals(b[0]) and a[2]["read_points"] == 50
    assert not a[0].equals(read_core_points([manifest], ["index"], max_points=50, seed=4)[0])

    rankings, record = score_feature_sets([manifest], ["planarity_k100"], {"ig": {}, "relieff": {"samples": 50}},
                                          threads=2)
    assert record["methods"]["ig"]["undefined"] == 0                     # buffer rows never counted
    # an exact score, not a training: the feature is the class plus noise of sd 0.1, so IG is the
    # classes' entropy, 1.580 +- 0.004 bits over 20 draws of such data (1.567-1.585); a feature of
    # pure noise scores 0 under MDL discretisation
    assert rankings["ig"].scores["planarity_k100"] > 0.5
