"""The ranking stage as the workflow will run it: tiles on disk -> scores -> selections ->
subsets JSON, figures and per-subset tables."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss.errors import CloudFormatError
from pcss.report.ranking_figures import write_ranking_figures
from pcss.selection import (load_subsets_config, materialise_subset, rank, read_scores_json,
                            read_scoring_inputs, resolve_subsets, select_features, write_scores_json,
                            write_subsets_json)


def write_tiles(folder, informative_table, n_tiles=2, n=1500):
    feats, clouds = [], []
    for i in range(n_tiles):
        table, y = informative_table(n, seed=i)
        rng = np.random.default_rng(i)
        # The remaining Chapter 4 columns, as noise, so the table has all nine features.
        for name in ("anisotropy", "eigenentropy", "surface_variation"):
            table = table.append_column(f"{name}_k100", pa.array(rng.random(n).astype(np.float32)))
        cloud = pa.table({"x": rng.random(n), "y": rng.random(n), "z": rng.random(n),
                          "intensity": rng.random(n).astype(np.float32),
                          "class": pa.array(np.where(rng.random(n) < 0.05, -1, y), pa.int32())})
        feats.append(folder / f"features_{i}.parquet")
        clouds.append(folder / f"cloud_{i}.parquet")
        pq.write_table(table, feats[-1])
        pq.write_table(cloud, clouds[-1])
    return feats, clouds


def test_stage_flow(tmp_path, informative_table):
    config = load_subsets_config("oakland_sample")
    feats, clouds = write_tiles(tmp_path, informative_table)
    table, classes = read_scoring_inputs(feats, clouds, config.feature_columns, config.label)
    rankings = rank(config, table, classes, overrides={"relieff": {"workers": 2}})
    assert all(r.ignored > 0 and r.points + r.ignored == 3000 for r in rankings.values())
    selections = select_features(config, rankings)
    resolved = resolve_subsets(config, selections, rankings)
    for m in ("ig", "chi2"):
        assert {"height_difference_k100", "planarity_k100", "verticality_k100"} >= set(selections[m].selected)

    write_scores_json(tmp_path / "out" / "scores.json", rankings)
    write_subsets_json(tmp_path / "out" / "subsets.json", config, resolved, selections, rankings)
    figures = write_ranking_figures({m: r.scores for m, r in rankings.items()},
                                    {m: s.as_dict() for m, s in selections.items()},
                                    tmp_path / "out" / "figures", config.dataset,
                                    suffix=config.column_suffix)
    assert len(figures) == 2 * len(config.methods)
    assert read_scores_json(tmp_path / "out" / "scores.json") == {m: r.scores for m, r in rankings.items()}
    doc = json.loads((tmp_path / "out" / "subsets.json").read_text())
    assert doc["scoring"]["ig"]["ignored"] == rankings["ig"].ignored

    o3 = materialise_subset(resolved["O3"], clouds[0], feats[0], tmp_path / "out" / "O3.parquet")
    assert o3.column_names == [*resolved["O3"].columns, "class"]
    assert o3.num_rows == 1500


def test_scoring_inputs_must_be_row_aligned(tmp_path, informative_table):
    feats, clouds = write_tiles(tmp_path, informative_table, n_tiles=1, n=100)
    pq.write_table(pq.read_table(clouds[0]).slice(0, 90), clouds[0])
    with pytest.raises(CloudFormatError, match="features_0.parquet.*100 rows.*90"):
        read_scoring_inputs(feats, clouds, ["planarity_k100"])
