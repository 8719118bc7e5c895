"""The Chapter 4 point stage on a small synthetic street: reading a subset's split, training
items, training RandLA-Net in the one loop, resuming, and scoring every test point."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch

from pcss.io.canonical import with_metadata
from pcss.points.data import FeatureScaling, SamplingConfig, TrainingSamples, predict_split, read_split, subsample
from pcss.points.jobs import evaluate_randlanet, load_point_model, train_randlanet
from pcss.results.metrics import read_metrics
from pcss.train import load_weights

CLASSES = ["ground", "facade", "pole"]
# small patches: k 8 and four layers (the last holds 2048 / 128 = 16 points >= k)
SAMPLING = {"num_points": 2048, "k": 8, "ratios": [4, 4, 4, 2], "grid": 0.1, "workers": 1}
DIMS = [8, 16, 32, 64]


def street(n: int, seed: int, x0: float = 0.0):
    """Ground (z ~ 0), a facade (y ~ 8, vertical) and poles, with RGB and one geometric feature."""
    rng = np.random.default_rng(seed)
    kind = rng.choice(3, size=n, p=[0.6, 0.3, 0.1])
    x = x0 + rng.uniform(0, 40, n)
    y = np.where(kind == 1, 8 + rng.normal(0, 0.03, n), rng.uniform(-4, 8, n))
    z = np.where(kind == 0, rng.normal(0, 0.02, n), rng.uniform(0, 6, n))
    poles = kind == 2
    x[poles] = x0 + np.round(rng.uniform(0, 40, poles.sum()) / 8) * 8 + rng.normal(0, 0.05, poles.sum())
    y[poles] = rng.normal(0, 0.05, poles.sum())
    rgb = np.clip(np.array([[90, 90, 90], [200, 160, 120], [60, 60, 200]])[kind] + rng.normal(0, 20, (n, 3)), 0, 255)
    vert = np.clip((kind > 0) + rng.normal(0, 0.1, n), 0, 1).astype(np.float32)
    vert[60:63] = np.nan                                  # undefined features become 0
    return np.column_stack([x, y, z]), rgb, vert, kind


def write_split(root: Path, name: str, n: int, seed: int, tiles: int = 2) -> Path:
    """A subset split directory as the ranking stage writes it: one Parquet per tile, a manifest."""
    out = root / name
    out.mkdir(parents=True)
    entries = []
    for t in range(tiles):
        xyz, rgb, vert, kind = street(n // tiles, seed + t, x0=40.0 * t)
        core = np.ones(len(xyz), bool)
        core[:50] = False                                 # buffer points: another tile's
        labels = np.where(core, kind, 0)
        table = pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "r": rgb[:, 0].astype(np.float32),
                          "g": rgb[:, 1].astype(np.float32), "b": rgb[:, 2].astype(np.float32),
                          "verticality_k100": vert, "class": labels, "core": core})
        table = with_metadata(table, {"class_names": CLASSES, "offset": [500.0, 100.0, 0.0], "subset": "T8"})
        path = out / f"{t}_0.parquet"
        pq.write_table(table, path)
        entries.append({"table": str(path), "points": table.num_rows, "core_points": int(core.sum())})
    (out / "manifest.json").write_text(json.dumps({"subset": "T8", "tiles": entries}))
    return out


def settings(**over):
    s = {"subset": "T8", "subset_label": "T_8", "neighbourhood": "k100-d0.5",
         "network_options": {"dims": DIMS, "feature_dim": 8, "bn_momentum": 0.1}, "sampling": SAMPLING,
         "training": {"epochs": 4, "steps_per_epoch": 6, "batch_size": 2, "optimizer": "adam", "lr": 0.01,
                      "lr_decay": 0.95, "seed": 3, "threads": 1},
         "class_weights": "inverse_frequency", "class_weight_eps": 0.02, "val_fraction": 0.1, "val_buffer": 2.0,
         "seed": 3}
    s.update(over)
    return s


@pytest.fixture(scope="module")
def splits(tmp_path_factory):
    root = tmp_path_factory.mktemp("subsets")
    return {"train": write_split(root, "train", 12_000, 0), "test": write_split(root, "test", 6_000, 10)}


@pytest.fixture(scope="module")
def trained(splits, tmp_path_factory):
    out = tmp_path_factory.mktemp("model")
    info = train_randlanet([splits["train"]], out / "randlanet.safetensors", settings(),
                           checkpoints=out / "ck", dataset="street", progress=False)
    return out, info


def test_a_split_is_its_tiles_core_points_with_the_subset_columns(splits):
    cloud = read_split(splits["train"])
    assert len(cloud) == 12_000 - 2 * 50
    assert cloud.columns == ["r", "g", "b", "verticality_k100"] and cloud.class_names == CLASSES
    assert cloud.offset == [500.0, 100.0, 0.0]
    assert np.isfinite(cloud.features).all() and (cloud.features[10:13, 3] == 0).all()
    assert set(np.unique(cloud.labels)) == {0, 1, 2}


def test_training_items_depend_only_on_the_epoch(splits):
    cfg = SamplingConfig.from_dict(SAMPLING)
    sub = subsample(read_split(splits["train"]), cfg)
    a, b = TrainingSamples(sub, 4, cfg, seed=1), TrainingSamples(sub, 4, cfg, seed=1)
    a.set_epoch(2), b.set_epoch(1), b.set_epoch(2)
    item_a, item_b = a[3], b[3]
    assert torch.equal(item_a["inputs"][0], item_b["inputs"][0]) and torch.equal(item_a["target"], item_b["target"])
    features, coords, neighbours, pool, upsample = item_a["inputs"]
    assert features.shape == (2048, 7) and [c.shape[0] for c in coords] == [2048, 512, 128, 32]
    assert neighbours[0].shape == (2048, 8) and pool[0].shape == (512, 8) and upsample[0].shape == (2048, 1)
    # centred in x, y and z, and scaled: the box's largest side is 1 (Open3D-ML's normalize)
    assert np.abs(features[:, :3].numpy().mean(axis=0)).max() < 1e-3
    assert abs(float((features[:, :3].max(0).values - features[:, :3].min(0).values).max()) - 1.0) < 1e-5
    a.set_epoch(3)
    assert not torch.equal(a[3]["inputs"][0], item_a["inputs"][0])


def test_training_lowers_the_loss_and_scores_every_test_point(trained, splits, tmp_path):
    out, info = trained
    history = json.loads((out / "randlanet.history.json").read_text())
    losses = [e["train_loss"] for e in history["epochs"]]
    # benchmarks/threshold_spread.py points_stage (3 data / training seeds x 1 / 2 threads, after
    # the validation region and Open3D-ML's patch preprocessing): loss ratio 0.075 +- 0.016 (39 sd
    # below 0.7); OA minus the majority class's share (0.60) 0.374 +- 0.003 (82 sd above 0.1)
    assert losses[-1] < 0.7 * losses[0], losses
    assert info["architecture"]["in_channels"] == 7 and info["columns"] == ["r", "g", "b", "verticality_k100"]
    doc = evaluate_randlanet(out / "randlanet.safetensors", splits["test"], tmp_path / "m.json", tmp_path / "r.npz",
                             split="test", dataset="street", device="cpu", progress=False)
    test = read_split(splits["test"])
    assert doc["points"] == int((test.labels >= 0).sum()) == len(test)       # every labelled point counted
    support = np.array([doc["per_class"][c]["support"] for c in CLASSES])
    assert doc["overall_accuracy"] > support.max() / support.sum() + 0.1, doc["overall_accuracy"]
    assert read_metrics(tmp_path / "m.json")["run"]["variant_label"] == "T_8"
    with np.load(tmp_path / "r.npz", allow_pickle=False) as z:
        assert z["xyz"].shape[0] == z["pred"].shape[0] == len(test) and (z["pred"] >= 0).all()


def test_predictions_cover_every_original_point(trained, splits):
    model, sidecar = load_point_model(trained[0] / "randlanet.safetensors")
    cloud = read_split(splits["test"])
    labels, info = predict_split(model, cloud, SamplingConfig.from_dict(sidecar["sampling"]))
    assert labels.shape == (len(cloud),) and labels.min() >= 0 and labels.max() < 3
    assert info["passes"] >= 1 and info["subsampled_points"] < len(cloud)


def test_a_resumed_training_equals_an_uninterrupted_one(splits, tmp_path):
    short = settings(training={**settings()["training"], "epochs": 2})
    train_randlanet([splits["train"]], tmp_path / "a.safetensors", short, checkpoints=tmp_path / "ck_a",
                    progress=False)
    resumed = train_randlanet([splits["train"]], tmp_path / "a.safetensors", settings(),
                              checkpoints=tmp_path / "ck_a", progress=False)          # epochs 3-4 only
    whole = train_randlanet([splits["train"]], tmp_path / "b.safetensors", settings(), checkpoints=tmp_path / "ck_b",
                            progress=False)
    a, _ = load_weights(tmp_path / "a.safetensors")
    b, _ = load_weights(tmp_path / "b.safetensors")
    assert resumed["epochs_trained"] == whole["epochs_trained"] == 4
    assert all(torch.equal(a[k], b[k]) for k in b)
    # the time of every epoch, not only of those the resuming process ran
    epochs = json.loads((tmp_path / "a.history.json").read_text())["epochs"]
    assert resumed["train_seconds"] == pytest.approx(sum(e["seconds"] for e in epochs))
    assert resumed["train_seconds"] > sum(e["seconds"] for e in epochs[2:])
    assert len(epochs) == 4


def test_the_best_epoch_is_picked_on_a_region_of_the_training_split(trained):
    out, info = trained
    history = json.loads((out / "randlanet.history.json").read_text())
    scores = [e["val_miou"] for e in history["epochs"]]
    assert all(s is not None for s in scores)
    assert info["best_epoch"] == 1 + int(np.argmax(scores)) and info["best_val_miou"] == max(scores)
    region = info["validation"]
    assert region["mode"] == "region" and region["buffer_m"] == 2.0 and region["patches"] >= 1
    assert region["val_points"] + region["train_points"] + region["left_out_points"] == 12_000 - 2 * 50
    assert info["train_points"] == region["train_points"]


def test_a_named_validation_split_validates_and_trains_nothing(splits, tmp_path):
    info = train_randlanet([splits["train"]], tmp_path / "m.safetensors", settings(training={
        **settings()["training"], "epochs": 1}), checkpoints=tmp_path / "ck", val_dir=splits["test"],
        progress=False)
    assert info["validation"]["mode"] == "split" and info["validation"]["source"] == str(splits["test"])
    assert info["train_points"] == 12_000 - 2 * 50                 # the whole training split trains



def test_a_cloud_moved_anywhere_gets_the_same_labels(trained, splits):
    """Each patch is centred in x, y and z and scaled to its box (Open3D-ML's Toronto-3D
    preprocessing): position and height never reach the network, as the classic models' tests
    move a cloud. Only grid cells that float32 rounding moves may differ."""
    from dataclasses import replace

    model, sidecar = load_point_model(trained[0] / "randlanet.safetensors")
    scaling = FeatureScaling.from_dict(sidecar["feature_scaling"])
    cloud = scaling.apply(read_split(splits["test"]))
    cfg = SamplingConfig.from_dict(sidecar["sampling"])
    labels, _ = predict_split(model, cloud, cfg)
    for shift in ([0.0, 0.0, 15.0], [1000.0, 1000.0, 15.0]):
        moved = replace(cloud, xyz=(cloud.xyz.astype(np.float64) + shift).astype(np.float32))
        same = float((predict_split(model, moved, cfg)[0] == labels).mean())
        assert same >= 0.99, (shift, same)


def test_geometric_columns_are_standardised_and_colours_kept():
    from pcss.points.data import Cloud

    rng = np.random.default_rng(0)
    feats = np.column_stack([rng.uniform(0, 255, 500), 3 + 0.1 * rng.normal(size=500)]).astype(np.float32)
    cloud = Cloud(np.zeros((500, 3), np.float32), feats, np.zeros(500, np.int64), ["r", "linearity_k100"], ["a"])
    scaling = FeatureScaling.fit([cloud])
    scaled = scaling.apply(cloud).features
    np.testing.assert_array_equal(scaled[:, 0], feats[:, 0])                 # RGB as stored, 0-255
    assert abs(scaled[:, 1].mean()) < 1e-4 and abs(scaled[:, 1].std() - 1) < 1e-3
    assert FeatureScaling.from_dict(scaling.to_dict()) == scaling
    with pytest.raises(ValueError, match="standard deviations"):
        FeatureScaling.from_dict({**scaling.to_dict(), "std": [1.0, 0.0]})
