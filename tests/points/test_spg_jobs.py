"""Superpoint Graph's jobs on a small synthetic street: tiles -> superpoint tables -> the split's
graph -> a model trained in the one loop -> every labelled test point scored."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch

from pcss.errors import CloudFormatError
from pcss.io.canonical import with_metadata
from pcss.points.data import read_split
from pcss.points.partition import PartitionConfig, write_superpoint_part
from pcss.points.spg_data import read_graph
from pcss.points.spg_jobs import build_graph, evaluate_spg, load_spg_model, train_spg
from pcss.results.metrics import read_metrics
from pcss.train.model_files import ModelFileError

CLASSES = ["ground", "facade", "pole"]


def street(n: int, seed: int, x0: float):
    """Ground (z ~ 0), a facade (y ~ 8) and poles every 8 m, with RGB."""
    rng = np.random.default_rng(seed)
    kind = rng.choice(3, size=n, p=[0.55, 0.3, 0.15])
    x = x0 + rng.uniform(0, 30, n)
    y = np.where(kind == 1, 8 + rng.normal(0, 0.03, n), rng.uniform(-4, 8, n))
    z = np.where(kind == 0, rng.normal(0, 0.02, n), rng.uniform(0, 6, n))
    poles = kind == 2
    x[poles] = x0 + 4 + np.round(rng.uniform(0, 22, poles.sum()) / 8) * 8 + rng.normal(0, 0.05, poles.sum())
    y[poles] = rng.normal(0, 0.05, poles.sum())
    rgb = np.clip(np.array([[90, 90, 90], [200, 160, 120], [60, 60, 200]])[kind] + rng.normal(0, 20, (n, 3)), 0, 255)
    return np.column_stack([x, y, z]), rgb, kind


def write_split(root: Path, name: str, n: int, seed: int, tiles: int = 2) -> tuple[Path, Path]:
    """(tiles folder, subset folder) as the conversion and the ranking stage write them."""
    tiles_dir, subset_dir = root / "tiles" / name, root / "subsets" / name
    tiles_dir.mkdir(parents=True)
    subset_dir.mkdir(parents=True)
    tile_entries, subset_entries = [], []
    for t in range(tiles):
        xyz, rgb, kind = street(n // tiles, seed + t, x0=30.0 * t)
        core = np.ones(len(xyz), bool)
        core[:40] = False                                 # buffer points: another tile's
        labels = np.where(core, kind, -1).astype(np.int32)
        meta = {"class_names": CLASSES, "offset": [500.0, 100.0, 0.0]}
        tile = with_metadata(pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "class": labels,
                                       "point_index": np.arange(len(xyz)), "core": core}), meta)
        tile_path = tiles_dir / f"{t}_0.parquet"
        pq.write_table(tile, tile_path)
        tile_entries.append({"file": tile_path.name, "points": tile.num_rows})
        table = with_metadata(pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                                        "r": rgb[:, 0].astype(np.float32), "g": rgb[:, 1].astype(np.float32),
                                        "b": rgb[:, 2].astype(np.float32), "class": labels, "core": core}),
                              {**meta, "subset": "D9"})
        path = subset_dir / tile_path.name
        pq.write_table(table, path)
        subset_entries.append({"table": str(path), "tile": str(tile_path), "points": table.num_rows,
                               "core_points": int(core.sum())})
    (tiles_dir / "manifest.json").write_text(json.dumps({"tiles": tile_entries}))
    (subset_dir / "manifest.json").write_text(json.dumps({"subset": "D9", "tiles": subset_entries}))
    return tiles_dir, subset_dir


PARTITION = PartitionConfig.from_dict({"voxel": 0.1, "reg_strength": 0.1})


def settings(**over):
    s = {"subset": "D9", "subset_label": "D_9", "neighbourhood": None, "network_options": {"iterations": 3},
         "partition": PARTITION.to_dict(), "adjacency": "knn",
         "sampling": {"points": 32, "min_points": 8, "neighbourhoods": 20, "order": 2, "max_superpoints": 64,
                      "rotate": True, "jitter": 0.01, "jitter_clip": 0.05, "test_samples": 2},
         "training": {"epochs": 12, "steps_per_epoch": 3, "batch_size": 2, "optimizer": "adam", "lr": 0.01,
                      "lr_decay": 0.7, "lr_steps": [4], "grad_clip_value": 1.0, "seed": 3, "threads": 1},
         "class_weights": "none", "class_weight_eps": 0.02, "val_fraction": 0.2, "val_buffer": 1.0, "seed": 3}
    s.update(over)
    return s


@pytest.fixture(scope="module")
def street_graphs(tmp_path_factory):
    root = tmp_path_factory.mktemp("spg")
    out = {}
    for split, n, seed in (("train", 16_000, 0), ("test", 8_000, 10)):
        tiles_dir, subset_dir = write_split(root, split, n, seed)
        parts = root / "superpoints" / split / "part0"
        write_superpoint_part(sorted(tiles_dir.glob("*.parquet")), parts, PARTITION)
        graph = root / "superpoints" / split / "graph.npz"
        build_graph(tiles_dir, [parts], graph, adjacency="knn", voxel=PARTITION.voxel)
        out[split] = (graph, subset_dir)
    return root, out


def test_the_graph_is_row_aligned_with_the_subset_and_links_tiles(street_graphs):
    _, graphs = street_graphs
    graph_path, subset_dir = graphs["train"]
    graph, cloud = read_graph(graph_path), read_split(subset_dir)
    assert len(graph["superpoint"]) == len(cloud) and graph["tiles"].tolist() == ["0_0", "1_0"]
    assert graph["histogram"].sum() == int((cloud.labels >= 0).sum())
    first = graph["superpoint"][:graph["tile_points"][0]]
    tile_of = np.zeros(len(graph["size"]), int)
    tile_of[graph["superpoint"][graph["tile_points"][0]:]] = 1
    assert first.max() < graph["superpoint"][graph["tile_points"][0]:].min()     # ids shifted per tile
    assert np.any(tile_of[graph["source"]] != tile_of[graph["target"]])          # superedges across tiles


@pytest.fixture(scope="module")
def trained(street_graphs):
    root, graphs = street_graphs
    model = root / "models" / "spg.safetensors"
    sidecar = train_spg([graphs["train"][0]], [graphs["train"][1]], model, settings(),
                        checkpoints=root / "ckpt", threads=1, dataset="street", progress=False)
    return root, graphs, model, sidecar


def test_training_runs_the_one_loop_with_the_reference_schedule(trained):
    root, _, model, sidecar = trained
    history = json.loads((root / "ckpt" / "history.json").read_text())
    lrs = [e["lr"] for e in history["epochs"]]
    assert lrs[:4] == [0.01] * 4 and lrs[4:] == pytest.approx([0.007] * 8)     # x0.7 after epoch 4
    assert sidecar["validation"]["mode"] == "region" and sidecar["validation"]["val_superpoints"] > 0
    assert all(e["val_miou"] is not None for e in history["epochs"])
    assert sidecar["training"]["grad_clip_value"] == 1.0 and sidecar["adjacency"] == "knn"
    net, side = load_spg_model(model)
    assert side["columns"] == ["r", "g", "b"] and side["feature_scaling"]["mean"] == [127.5] * 3


def test_a_resumed_training_equals_an_uninterrupted_one(street_graphs, tmp_path):
    _, graphs = street_graphs
    s = settings()

    def run(name, epochs):
        short = {**s, "training": {**s["training"], "epochs": epochs}}
        train_spg([graphs["train"][0]], [graphs["train"][1]], tmp_path / f"{name}.safetensors", short,
                  checkpoints=tmp_path / name, threads=1, progress=False)

    run("whole", 4)
    run("resumed", 2)
    run("resumed", 4)
    a = json.loads((tmp_path / "whole" / "history.json").read_text())["epochs"]
    b = json.loads((tmp_path / "resumed" / "history.json").read_text())["epochs"]
    assert [e["train_loss"] for e in a] == [e["train_loss"] for e in b]
    from safetensors.torch import load_file
    wa, wb = load_file(str(tmp_path / "whole.safetensors")), load_file(str(tmp_path / "resumed.safetensors"))
    assert all(torch.equal(wa[k], wb[k]) for k in wa)


def test_every_labelled_test_point_is_scored_with_the_oracle_beside(trained, tmp_path):
    _, graphs, model, _ = trained
    graph, subset = graphs["test"]
    doc = evaluate_spg(model, graph, subset, tmp_path / "m.json", tmp_path / "r.npz", split="test",
                       dataset="street", device="cpu", threads=1)
    back = read_metrics(tmp_path / "m.json")
    cloud = read_split(subset)
    assert np.asarray(back["confusion_matrix"]).sum() == int((cloud.labels >= 0).sum())
    assert 0.9 < doc["test_pass"]["oracle_oa"] <= 1.0
    # OA over 8 runs (training seeds 1-5 on 1 thread, 1-3 on 2): 0.961-0.969, mean 0.965, sd 0.003;
    # the majority class scores 0.558, an untrained network about 1/3. The floor is 55 sd below.
    assert doc["overall_accuracy"] >= 0.8
    assert back["run"]["method"] == "spg" and doc["test_pass"]["draws"] == 2


def test_a_graph_of_other_tiles_is_refused_naming_it(street_graphs):
    _, graphs = street_graphs
    with pytest.raises(CloudFormatError, match="rebuild the graph"):
        train_spg([graphs["test"][0]], [graphs["train"][1]], Path("/nonexistent/m.safetensors"), settings(),
                  checkpoints=Path("/nonexistent/c"), progress=False)


def test_a_sidecar_that_disagrees_with_itself_is_refused(trained, tmp_path):
    _, _, model, _ = trained
    side = json.loads(model.with_suffix(".json").read_text())
    side["sampling"]["points"] = 64
    (tmp_path / "m.safetensors").write_bytes(model.read_bytes())
    (tmp_path / "m.json").write_text(json.dumps(side))
    with pytest.raises(ModelFileError, match="architecture/points"):
        load_spg_model(tmp_path / "m.safetensors")


def _las(path: Path, xyz, kind, rgb=None) -> Path:
    import laspy

    header = laspy.LasHeader(point_format=3 if rgb is not None else 1, version="1.2")
    header.scales, header.offsets = [0.001] * 3, [500.0, 100.0, 0.0]
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.classification = np.array([2, 6, 1])[kind]
    if rgb is not None:
        las.red, las.green, las.blue = (rgb[:, 0], rgb[:, 1], rgb[:, 2])
    las.write(str(path))
    return path


def test_pcss_predict_partitions_a_las_and_labels_every_point(trained, tmp_path, capsys):
    import laspy

    from pcss.cli import main

    _, _, model, _ = trained
    xyz, rgb, kind = street(6000, 21, x0=0.0)
    source = _las(tmp_path / "street.las", xyz + [500.0, 100.0, 0.0], kind, np.round(rgb).astype(np.uint16))
    code = main(["predict", str(model), str(source), str(tmp_path / "out.las"), "--threads", "1", "--device", "cpu"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "superpoints" in out.out and "6000 points" in out.out
    assert "partitioning 6000 points" in out.err and "cut pursuit iteration 1:" in out.err
    predicted = np.asarray(laspy.read(tmp_path / "out.las").classification)
    assert predicted.max() < len(CLASSES)
    # the street's evaluation above: 0.961-0.969 over 8 trainings; every point ground would score 0.55
    assert (predicted == kind).mean() > 0.8


def test_pcss_predict_names_a_column_the_file_lacks(trained, tmp_path, capsys):
    from pcss.cli import main

    _, _, model, _ = trained
    xyz, _, kind = street(2000, 22, x0=0.0)
    source = _las(tmp_path / "grey.las", xyz + [500.0, 100.0, 0.0], kind)
    code = main(["predict", str(model), str(source), str(tmp_path / "out.las"), "--device", "cpu"])
    err = capsys.readouterr().err
    assert code == 2 and "pcss: error" in err and "red" in err and not (tmp_path / "out.las").exists()
