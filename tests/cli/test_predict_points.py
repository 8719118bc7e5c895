"""`pcss predict MODEL IN OUT` with a RandLA-Net model: a user's LAS / PLY labelled end to end.

A tiny RandLA-Net is trained the real way (``pcss.points.jobs.train_randlanet``) on two subset
split directories of a synthetic street (RGB as the subset tables hold it, 0-255, and a
verticality computed by pcss.features at k100-d0.5, relative to the tiles' offset); then the
command labels LAS and PLY files of another street in original coordinates. A classic model
still takes the classic path of the same command.
"""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

import laspy
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss import io
from pcss.cli import main
from pcss.io.canonical import with_metadata

CLASSES = ["ground", "facade", "pole"]
OFFSET = [500.0, 100.0, 20.0]          # z too: the network sees z in the training frame
LAS_CODES = np.array([2, 6, 1])          # the input files' own classification of ground/facade/pole
SAMPLING = {"num_points": 2048, "k": 8, "ratios": [4, 4, 4, 2], "grid": 0.1}
COLUMNS = ["r", "g", "b", "verticality_k100"]


def street(n: int, seed: int, x0: float = 0.0):
    """Local coordinates (relative to OFFSET) of ground, a facade at y = 8 and poles every 8 m,
    8-bit colours per class, and the class."""
    rng = np.random.default_rng(seed)
    kind = rng.choice(3, size=n, p=[0.6, 0.3, 0.1])
    x = x0 + rng.uniform(0, 30, n)
    y = np.where(kind == 1, 8 + rng.normal(0, 0.03, n), rng.uniform(-4, 8, n))
    z = np.where(kind == 0, rng.normal(0, 0.02, n), rng.uniform(0, 6, n))
    poles = kind == 2
    x[poles] = x0 + np.round(rng.uniform(0, 30, poles.sum()) / 8) * 8 + rng.normal(0, 0.05, poles.sum())
    y[poles] = rng.normal(0, 0.05, poles.sum())
    base = np.array([[90, 90, 90], [200, 160, 120], [60, 60, 200]])[kind]
    rgb = np.clip(np.round(base + rng.normal(0, 15, (n, 3))), 0, 255).astype(np.uint16)
    return np.column_stack([x, y, z]), rgb, kind


def write_split(root: Path, name: str, n: int, seed: int) -> Path:
    """A subset split as the ranking stage writes it: a Parquet per tile (pcss metadata) and a manifest."""
    from pcss.features import compute_features

    out = root / name
    out.mkdir(parents=True)
    xyz, rgb, kind = street(n, seed)
    vert = compute_features(xyz, "k100-d0.5", ["verticality"], threads=1)["verticality_k100"]
    core = np.ones(n, bool)
    core[:20] = False
    table = pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "r": rgb[:, 0].astype(np.float32),
                      "g": rgb[:, 1].astype(np.float32), "b": rgb[:, 2].astype(np.float32),
                      "verticality_k100": vert, "class": kind.astype(np.int32), "core": core})
    path = out / "0_0.parquet"
    pq.write_table(with_metadata(table, {"class_names": CLASSES, "offset": OFFSET, "subset": "T8"}), path)
    (out / "manifest.json").write_text(json.dumps({"subset": "T8", "tiles": [
        {"table": str(path), "points": n, "core_points": int(core.sum())}]}))
    return out


def train_street_model(root: Path, seed: int = 3) -> Path:
    """RandLA-Net trained by the points stage on two small streets (seeded by ``seed``)."""
    from pcss.points.jobs import train_randlanet

    dirs = [write_split(root, "a", 5000, seed - 3), write_split(root, "b", 5000, seed - 2)]
    settings = {"subset": "T8", "subset_label": "T_8", "neighbourhood": "k100-d0.5",
                "network_options": {"dims": [8, 16, 32, 64], "feature_dim": 8, "bn_momentum": 0.1},
                "sampling": SAMPLING,
                "training": {"epochs": 4, "steps_per_epoch": 6, "batch_size": 2, "optimizer": "adam",
                             "lr": 0.01, "seed": seed, "threads": 1},
                "class_weights": "inverse_frequency", "class_weight_eps": 0.02, "val_fraction": 0.1,
                "val_buffer": 2.0, "seed": seed}
    path = root / "randlanet.safetensors"
    info = train_randlanet(dirs, path, settings, checkpoints=root / "ck", dataset="street", progress=False)
    assert info["columns"] == COLUMNS and info["kind"] == "point network"
    return path


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    return train_street_model(tmp_path_factory.mktemp("points_model"))


@pytest.fixture(scope="module")
def user_street():
    xyz, rgb, kind = street(6000, 7)
    xyz = xyz + np.array(OFFSET)             # a user's file: original coordinates
    xyz[-1] = [xyz[:, 0].max() + 50, 100.0, 20.0]   # a lone point: undefined features (0 in the inputs)
    return xyz, rgb, kind


def write_las(path: Path, xyz, kind, rgb=None) -> Path:
    header = laspy.LasHeader(point_format=3 if rgb is not None else 1, version="1.2")
    header.scales, header.offsets = [0.001] * 3, OFFSET
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.classification = LAS_CODES[kind]
    if rgb is not None:
        las.red, las.green, las.blue = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    las.write(str(path))
    return path


def _predict(args, capsys) -> tuple[int, str, str]:
    code = main(["predict", *map(str, args)])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_a_las_is_labelled_with_class_indices_and_keeps_its_own_classification(model, user_street, tmp_path,
                                                                               capsys):
    xyz, rgb, kind = user_street
    source = write_las(tmp_path / "street16.las", xyz, kind, rgb.astype(np.uint32) * 257)   # 16-bit colours
    target = tmp_path / "labelled.laz"
    code, out, err = _predict([model, source, target, "--threads", "1", "--device", "cpu"], capsys)
    assert code == 0, err
    assert "16-bit colours" in err and "divided by 257" in err
    assert "6000 points" in out and "passes" in out and "class index: 0 ground" in out and "2 pole" in out
    las, original = laspy.read(target), laspy.read(source)
    assert len(las.points) == len(original.points) == 6000
    np.testing.assert_allclose(las.x, original.x, atol=1e-3)
    predicted = np.asarray(las.classification)
    assert predicted.max() < len(CLASSES)                                         # every point: a class index
    # the inputs are what the network was trained on (frame, colours, features): it labels the street
    # benchmarks/threshold_spread.py predict_points (3 training seeds x 1 / 2 threads, after the
    # validation region and Open3D-ML's patch preprocessing): 0.984 +- 0.015 (0.966-0.996), 5.8 sd
    # above 0.9; labelling every point ground would score 0.60
    assert (predicted[:-1] == kind[:-1]).mean() > 0.9
    np.testing.assert_array_equal(np.asarray(las["label"]), LAS_CODES[kind])      # its own, as extra bytes
    assert io.metadata(io.read(target))["class_names"] == CLASSES

    # the same street with 8-bit colours gets the same labels: 16-bit colours are scaled to 0-255
    eight = write_las(tmp_path / "street8.las", xyz, kind, rgb)
    code, _, err = _predict([model, eight, tmp_path / "labelled8.las", "--threads", "1"], capsys)
    assert code == 0 and "16-bit" not in err
    np.testing.assert_array_equal(np.asarray(laspy.read(tmp_path / "labelled8.las").classification), predicted)


def test_a_ply_gets_a_class_column(model, user_street, tmp_path, capsys):
    xyz, rgb, kind = user_street
    table = io.make_table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "red": rgb[:, 0], "green": rgb[:, 1],
                           "blue": rgb[:, 2]})
    source = tmp_path / "street.ply"
    io.write(table, source, pcss_comments=False)   # as another program writes it: uchar colours
    target = tmp_path / "labelled.ply"
    code, out, err = _predict([model, source, target, "--threads", "1", "--column", "pred"], capsys)
    assert code == 0, err
    result = io.read(target)
    assert result.num_rows == 6000 and "pred" in result.column_names
    pred = result.column("pred").to_numpy()
    assert pred.min() >= 0 and pred.max() < len(CLASSES) and "pred = class index" in out


def test_the_inputs_follow_the_models_column_order(user_street):
    """Cloud columns as stored, computed features, undefined ones 0, in the sidecar's order."""
    from pcss.points.apply import model_cloud

    xyz, rgb, kind = user_street
    table = io.make_table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "red": rgb[:, 0], "green": rgb[:, 1],
                           "blue": rgb[:, 2]})
    def unscaled(columns):   # identity statistics: the values as the cloud gives them
        return {"columns": columns, "mean": [0.0] * len(columns), "std": [1.0] * len(columns)}

    sidecar = {"columns": COLUMNS, "neighbourhood": "k100-d0.5", "class_names": CLASSES, "offset": OFFSET,
               "feature_scaling": unscaled(COLUMNS)}
    cloud, notes = model_cloud(table, sidecar, threads=1)
    assert cloud.columns == COLUMNS and notes == []
    np.testing.assert_array_equal(cloud.features[:, :3], rgb.astype(np.float32))
    np.testing.assert_allclose(cloud.xyz, xyz - np.array(OFFSET), atol=1e-4)      # the training's frame
    assert cloud.features[-1, 3] == 0 and np.isfinite(cloud.features).all()       # the lone point
    assert (cloud.features[kind == 1, 3].mean() > 0.8) and (cloud.features[kind == 0, 3].mean() < 0.2)
    order = ["verticality_k100", "b", "g", "r"]
    reordered, _ = model_cloud(table, {**sidecar, "columns": order, "feature_scaling": unscaled(order)}, threads=1)
    np.testing.assert_array_equal(reordered.features, cloud.features[:, ::-1])


def test_a_model_with_rgb_refuses_a_cloud_without_colour(model, user_street, tmp_path, capsys):
    xyz, _, kind = user_street
    source = write_las(tmp_path / "grey.las", xyz, kind)
    target = tmp_path / "out.las"
    code, _, err = _predict([model, source, target], capsys)
    assert code == 2 and not target.exists()
    assert err.startswith(f"pcss: error: {source}: the model needs column 'r' (RGB"), err


def test_options_of_the_other_kind_are_errors(model, user_street, tmp_path, capsys):
    xyz, rgb, kind = user_street
    source = write_las(tmp_path / "street.las", xyz, kind, rgb)
    code, _, err = _predict([model, source, tmp_path / "o.las", "--codes", "las", "--fill", "none"], capsys)
    assert code == 2 and "--codes, --fill: for classic models only" in err and str(model) in err
    classic = tmp_path / "m.pcssmodel"
    classic.write_bytes(b"never read")
    code, _, err = _predict([classic, source, tmp_path / "o.las", "--device", "cpu"], capsys)
    assert code == 2 and "--device: for point-network models only" in err


def test_a_pickle_renamed_safetensors_or_another_kind_of_model_is_refused(model, user_street, tmp_path, capsys):
    xyz, rgb, kind = user_street
    source = write_las(tmp_path / "street.las", xyz, kind, rgb)
    fake = tmp_path / "evil.safetensors"
    fake.write_bytes(pickle.dumps({"weights": [1, 2, 3]}))
    shutil.copy(model.with_suffix(".json"), fake.with_suffix(".json"))
    code, _, err = _predict([fake, source, tmp_path / "o.las"], capsys)
    assert code == 2 and err.startswith(f"pcss: error: {fake}: ") and "Traceback" not in err, err
    other = tmp_path / "range.safetensors"
    shutil.copy(model, other)
    side = json.loads(model.with_suffix(".json").read_text())
    other.with_suffix(".json").write_text(json.dumps({**side, "kind": "range-image network"}))
    code, _, err = _predict([other, source, tmp_path / "o.las"], capsys)
    assert code == 2 and f"{other}: not a point network model" in err and "label-frames" in err, err
    assert not (tmp_path / "o.las").exists()


def test_a_classic_model_still_takes_the_classic_path(user_street, tmp_path, capsys):
    from pcss.classic.jobs import train_cell
    from pcss.features import compute_features

    xyz, rgb, kind = user_street
    local = xyz - np.array(OFFSET)
    features = pa.table(compute_features(local, "r1.5", ["planarity", "verticality", "height"], threads=1))
    tile = pa.table({"x": local[:, 0], "y": local[:, 1], "z": local[:, 2], "class": kind.astype(np.int32)})
    model = tmp_path / "rf.pcssmodel"
    train_cell([features], [tile], "r1.5", "rf", {"n_estimators": 5}, CLASSES, model_path=model,
               info_path=tmp_path / "rf.json", sample=3000, seed=0, threads=1, las_codes=[2, 6, 1],
               feature_names=["planarity", "verticality", "height"])
    source = write_las(tmp_path / "street.las", xyz, kind, rgb)
    target = tmp_path / "labelled.las"
    code, out, err = _predict([model, source, target, "--threads", "1"], capsys)
    assert code == 0, err
    assert "classified by the model" in out and "las codes" in out
    assert set(np.unique(np.asarray(laspy.read(target).classification))) <= {1, 2, 6}


def test_device_cuda_labels_as_the_cpu_does_or_is_a_clear_error(model, user_street, tmp_path, capsys):
    import torch

    xyz, rgb, kind = user_street
    source = write_las(tmp_path / "street.las", xyz, kind, rgb)
    code, _, err = _predict([model, source, tmp_path / "cuda.las", "--device", "cuda", "--threads", "1"], capsys)
    if not torch.cuda.is_available():
        assert code == 2 and "torch sees no CUDA GPU" in err and not (tmp_path / "cuda.las").exists()
        return
    assert code == 0, err
    assert _predict([model, source, tmp_path / "cpu.las", "--device", "cpu", "--threads", "1"], capsys)[0] == 0
    on_gpu, on_cpu = (np.asarray(laspy.read(tmp_path / f).classification) for f in ("cuda.las", "cpu.las"))
    assert (on_gpu == on_cpu).mean() > 0.99
