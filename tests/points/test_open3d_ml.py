"""Open3D-ML's RandLA-Net checkpoints as pcss models (``pcss import-model open3d-ml``, issue 27).

Offline: the checkpoints are made here by the installed Open3D-ML itself (its pipeline's
``save_ckpt``, its network seeded). A seeded network that was never trained labels every point
one class, or, with batch-norm statistics of the data, labels by its patches' random context
(two passes of one program then agree on 20-50 % of the points): nothing to compare. So the
seeded network first learns a street in 30 Adam steps (Open3D-ML's optimizer from the config,
on patches of another street), as a zoo checkpoint has learned its dataset; then ``pcss
predict`` and Open3D-ML's ``run_inference`` label the same street from its LAS, each as it
feeds the network (pcss from the file, its offset and 16-bit colours; Open3D-ML as its
Toronto3D class does: the coordinates minus UTM_OFFSET, 8-bit RGB), with the same voting
threshold (0.5). The share of points given the same label is printed.

Never skipped: environment.lock installs open3d-cpu (Open3D-ML included), so an Open3D-ML that
is missing or does not import (an ABI mismatch with the pinned torch) fails.
"""

from __future__ import annotations

import json
import os
import random
from pathlib import Path

import laspy
import numpy as np
import pytest
import torch
import yaml

from pcss.cli import main
from pcss.points.open3d_ml import DATASET_CLASSES, RANDLANET_CONFIGS, config_file, describe, read_config

pytestmark = pytest.mark.usefixtures("one_torch_thread")

UTM_OFFSET = np.array(DATASET_CLASSES["Toronto3D"].offset)
STREET_AT = UTM_OFFSET + [1200.0, 2300.0, 85.0]   # where the test street lies in Toronto-3D's UTM frame
POINTS, DIMS = 4096, [8, 16, 32, 64, 128]         # a small Toronto-3D network: a fast test
TARGETS = np.array([0, 3, 5])                      # ground, facade, pole -> Ground, Building, Pole
AGREEMENT = 0.99


@pytest.fixture(scope="module")
def o3d():
    """Open3D-ML's torch models, pipelines and Config."""
    import logging

    import open3d.ml.torch as ml3d
    from open3d.ml.utils import Config

    logging.getLogger().setLevel(logging.WARNING)   # its pipelines log every step at INFO
    return ml3d, Config


def street(n: int, seed: int):
    """Local coordinates of a street (ground, a facade at y = 8, poles every 8 m), 8-bit colours
    per class, and the class (0 ground, 1 facade, 2 pole)."""
    rng = np.random.default_rng(seed)
    kind = rng.choice(3, size=n, p=[0.6, 0.3, 0.1])
    x = rng.uniform(0, 30, n)
    y = np.where(kind == 1, 8 + rng.normal(0, 0.03, n), rng.uniform(-4, 8, n))
    z = np.where(kind == 0, rng.normal(0, 0.02, n), rng.uniform(0, 6, n))
    poles = kind == 2
    x[poles] = np.round(rng.uniform(0, 30, poles.sum()) / 8) * 8 + rng.normal(0, 0.05, poles.sum())
    y[poles] = rng.normal(0, 0.05, poles.sum())
    base = np.array([[90, 90, 90], [200, 160, 120], [60, 60, 200]])[kind]
    rgb = np.clip(np.round(base + rng.normal(0, 15, (n, 3))), 0, 255)
    return np.column_stack([x, y, z]), rgb.astype(np.uint16), kind


def train(network, optimizer, steps: int, seed: int = 3) -> float:
    """``steps`` Adam steps of Open3D-ML's network on 2 patches each of a street; the loss."""
    from torch.utils.data import default_collate

    from pcss.points.data import Cloud, SamplingConfig, sample_inputs, subsample
    from pcss.points.sampling import SpatiallyRegularSampler

    xyz, rgb, kind = street(12_000, seed)
    cfg = SamplingConfig(num_points=POINTS)
    sub = subsample(Cloud(xyz.astype(np.float32), rgb.astype(np.float32), TARGETS[kind], ["r", "g", "b"],
                          ["c"] * 8), cfg)
    sampler = SpatiallyRegularSampler(sub.xyz, POINTS, seed=seed, noise=0.5)
    for m in network.modules():          # batch-norm statistics that follow the data in 30 steps
        if isinstance(m, torch.nn.BatchNorm2d):
            m.momentum = 0.1
    network.train()
    for _ in range(steps):
        items = [sampler.next()[0] for _ in range(2)]
        (feats, coords, neighbours, pool, upsample), target = default_collate(
            [(sample_inputs(sub.xyz[i], sub.features[i], cfg), torch.from_numpy(sub.labels[i])) for i in items])
        scores = network({"features": feats, "coords": coords, "neighbor_indices": neighbours, "sub_idx": pool,
                          "interp_idx": upsample})
        loss = torch.nn.functional.cross_entropy(scores.transpose(1, 2), target)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return float(loss.detach())


def pipeline_of(o3d, config: Path, logs: Path):
    """Open3D-ML's SemanticSegmentation pipeline of a config, its network seeded, on the CPU."""
    ml3d, Config = o3d
    cfg = Config.load_from_file(str(config))
    torch.manual_seed(0)
    network = ml3d.models.RandLANet(**cfg.model)
    network.device = torch.device("cpu")            # set by the pipeline's runs, not by the model
    return ml3d.pipelines.SemanticSegmentation(network, device="cpu", **{**cfg.pipeline, "main_log_dir": str(logs)})


@pytest.fixture(scope="module")
def small_toronto(o3d, tmp_path_factory) -> tuple[Path, Path]:
    """(config, checkpoint): Toronto-3D's shipped config with patches of 4,096 points and
    narrower layers, and a checkpoint its pipeline wrote (save_ckpt) after 30 steps."""
    root = tmp_path_factory.mktemp("open3d_ml")
    cfg = yaml.safe_load(config_file("randlanet_toronto3d")[0].read_text())
    cfg["model"].update(num_points=POINTS, dim_output=DIMS)
    cfg["pipeline"]["optimizer"] = {"lr": 0.01}
    config = root / "randlanet_toronto3d_small.yml"
    config.write_text(yaml.safe_dump(cfg))
    pipeline = pipeline_of(o3d, config, root / "logs")
    pipeline.optimizer, pipeline.scheduler = pipeline.model.get_optimizer(pipeline.cfg)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)     # a module fixture runs before the tests' one_torch_thread
    try:
        assert train(pipeline.model, pipeline.optimizer, steps=30) < 0.3
    finally:
        torch.set_num_threads(threads)
    pipeline.scheduler.step()
    pipeline.save_ckpt(1)
    return config, Path(pipeline.cfg.logs_dir) / "checkpoint" / "ckpt_00001.pth"


def write_las(path: Path, xyz, rgb16) -> Path:
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales, header.offsets = [0.001] * 3, np.floor(STREET_AT)
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.red, las.green, las.blue = rgb16[:, 0], rgb16[:, 1], rgb16[:, 2]
    las.write(str(path))
    return path


def test_pcss_predict_labels_a_street_as_open3d_ml_does(o3d, small_toronto, tmp_path, capsys):
    config, checkpoint = small_toronto
    model = tmp_path / "toronto3d.safetensors"
    assert main(["import-model", "open3d-ml", str(checkpoint), "--config", str(config), str(model)]) == 0, \
        capsys.readouterr().err
    xyz, rgb, kind = street(12_000, seed=1)
    source = write_las(tmp_path / "street.las", xyz + STREET_AT, rgb.astype(np.uint32) * 257)   # 16-bit colours
    labelled = tmp_path / "labelled.las"
    code = main(["predict", str(model), str(source), str(labelled), "--threads", "1", "--device", "cpu"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "Open3D-ML's" in out.err and "divided by 257" in out.err and "class index: 0 Ground" in out.out
    ours = np.asarray(laspy.read(labelled).classification)

    # Open3D-ML from the same file, as its Toronto3D class feeds a PLY: minus UTM_OFFSET, float32, 8-bit RGB
    stored = laspy.read(source)
    points = (np.column_stack([stored.x, stored.y, stored.z]) - UTM_OFFSET).astype(np.float32)
    feat = (np.column_stack([stored.red, stored.green, stored.blue]) / 257).astype(np.float32)
    pipeline = pipeline_of(o3d, config, tmp_path / "logs")
    pipeline.load_ckpt(str(checkpoint))
    np.random.seed(0), random.seed(0)           # its sampler's global generators
    result = pipeline.run_inference({"point": points, "feat": feat, "label": (TARGETS[kind] + 1).astype(np.int32)})
    theirs = np.asarray(result["predict_labels"])
    capsys.readouterr()

    agreement = float((ours == theirs).mean())
    with capsys.disabled():
        print(f"\npcss predict and Open3D-ML's run_inference, one imported checkpoint: the same label on "
              f"{100 * agreement:.2f} % of {len(ours):,} points (the street's classes: pcss "
              f"{100 * (ours == TARGETS[kind]).mean():.2f} %, Open3D-ML {100 * (theirs == TARGETS[kind]).mean():.2f} %)")
    assert agreement >= AGREEMENT
    assert (ours == TARGETS[kind]).mean() > 0.9        # the network's decisions, not one class everywhere


def test_a_shipped_config_by_name_and_a_bare_state_dict(o3d, tmp_path, capsys):
    """Open3D-ML's Toronto-3D network as its config builds it (4,994,928 parameters), saved as a
    bare state dict, imported by the config's name; the sidecar says what prediction needs."""
    from pcss.points.jobs import load_point_model

    pipeline = pipeline_of(o3d, config_file("randlanet_toronto3d")[0], tmp_path / "logs")
    checkpoint = tmp_path / "toronto3d.pth"
    torch.save(pipeline.model.state_dict(), checkpoint)
    model = tmp_path / "toronto3d.safetensors"
    code = main(["import-model", "open3d-ml", str(checkpoint), "--config", "randlanet_toronto3d", str(model)])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "4,994,928 parameters" in out.out and "ignored: 0 Unclassified" in out.out
    network, sidecar = load_point_model(model)
    assert sidecar["class_names"] == ["Ground", "Road_markings", "Natural", "Building", "Utility_line", "Pole",
                                      "Car", "Fence"]
    assert sidecar["imported"]["label_ids"] == list(range(1, 9))
    assert sidecar["columns"] == ["red", "green", "blue"] and sidecar["feature_scaling"]["std"] == [1.0] * 3
    assert sidecar["offset"] == [627285.0, 4841948.0, 0.0]
    assert {k: sidecar["sampling"][k] for k in ("num_points", "k", "ratios", "grid", "recenter", "normalize",
                                                "threshold", "smoothing")} == {
        "num_points": 65536, "k": 16, "ratios": [4, 4, 4, 4, 2], "grid": 0.05, "recenter": [0, 1, 2],
        "normalize": "linear", "threshold": 0.5, "smoothing": 0.95}
    assert sidecar["imported"]["config"] == "randlanet_toronto3d" and sidecar["imported"]["epoch"] is None
    theirs = pipeline.model.state_dict()
    assert torch.equal(network.state_dict()["fc0.linear.weight"], theirs["fc0.weight"])

    # a trained model's sidecar has a training record; this one is valid only as imported
    side = model.with_suffix(".json")
    doc = json.loads(side.read_text())
    for edit, words in ((lambda d: d.pop("imported"), "'training' is a required property"),
                        (lambda d: d["imported"]["label_ids"].pop(), "imported/label_ids")):
        edited = {**doc, "imported": dict(doc["imported"], label_ids=list(doc["imported"]["label_ids"]))}
        edit(edited)
        side.write_text(json.dumps(edited))
        code = main(["predict", str(model), str(tmp_path / "in.las"), str(tmp_path / "out.las")])
        assert code == 2 and words in capsys.readouterr().err


EXPECTED = {   # config: (columns, feature scale, recentred axes, patch scaling, classes, first class) or refusal
    "randlanet_toronto3d": (["red", "green", "blue"], 1.0, [0, 1, 2], "linear", 8, "Ground"),
    "randlanet_semantic3d": (["red", "green", "blue"], 255.0, [0, 1], "none", 8, "man-made terrain"),
    "randlanet_s3dis": (["red", "green", "blue"], 1.0, [0, 1], "none", 13, "ceiling"),
    "randlanet_parislille3d": ([], None, [0, 1, 2], "none", 9, "ground"),
    "randlanet_semantickitti": ([], None, [0, 1], "none", 19, "car"),
    "randlanet_pandaset": "model.augment.recenter",
}


@pytest.mark.parametrize("name", RANDLANET_CONFIGS)
def test_each_shipped_randlanet_config_imports_or_is_refused_naming_the_key(name):
    from pcss.errors import ConfigError

    cfg = read_config(name)
    expected = EXPECTED[name]
    if isinstance(expected, str):
        with pytest.raises(ConfigError, match=f"^{name}: {expected}: .*pcss cannot represent"):
            describe(cfg.doc, cfg.label)
        return
    columns, scale, recenter, normalize, classes, first = expected
    sidecar = describe(cfg.doc, cfg.label)
    assert sidecar["columns"] == columns and sidecar["architecture"]["in_channels"] == 3 + len(columns)
    assert sidecar["feature_scaling"]["std"] == [scale] * len(columns)
    assert sidecar["sampling"]["recenter"] == recenter and sidecar["sampling"]["normalize"] == normalize
    assert len(sidecar["class_names"]) == classes and sidecar["class_names"][0] == first
    assert sidecar["sampling"]["num_points"] == cfg.doc["model"]["num_points"]
    assert sidecar["sampling"]["ratios"] == cfg.doc["model"]["sub_sampling_ratio"]
    assert bool(sidecar["imported"]["notes"]) == (name == "randlanet_semantickitti")   # xyz alone: in_channels 3


def test_pcss_knows_open3d_mls_dataset_classes_and_configs(o3d):
    """The table of dataset classes is Open3D-ML 0.20's: labels, Toronto-3D's offset, the configs."""
    import importlib
    import inspect

    for name, known in DATASET_CLASSES.items():
        module = importlib.import_module(f"open3d._ml3d.datasets.{name.lower()}")
        assert getattr(module, name).get_label_to_names() == dict(known.labels), name
    from open3d._ml3d.datasets.toronto3d import Toronto3DSplit

    assert f"self.UTM_OFFSET = {[int(v) for v in UTM_OFFSET]}" in inspect.getsource(Toronto3DSplit.__init__)
    shipped = config_file("randlanet_toronto3d")[0].parent
    assert sorted(RANDLANET_CONFIGS) == sorted(p.stem for p in shipped.glob("randlanet_*.yml"))


class RunsACommand:
    """A pickled object whose unpickling would run a command (what a full unpickler calls)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def test_a_checkpoint_holding_a_pickled_object_is_refused_and_creates_nothing(tmp_path, capsys):
    marker = tmp_path / "ran"
    checkpoint = tmp_path / "ckpt.pth"
    torch.save({"epoch": 1, "model_state_dict": {"fc0.weight": torch.zeros(8, 6)},
                "optimizer_state_dict": RunsACommand(marker)}, checkpoint)
    model = tmp_path / "out.safetensors"
    code = main(["import-model", "open3d-ml", str(checkpoint), "--config", "randlanet_toronto3d", str(model)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"pcss: error: {checkpoint}: refused: it holds a pickled object (")
    assert "system" in err and "weights_only=True" in err
    assert not marker.exists() and not model.exists() and not model.with_suffix(".json").exists()


def _config(tmp_path: Path, edit) -> Path:
    cfg = yaml.safe_load(config_file("randlanet_toronto3d")[0].read_text())
    edit(cfg)
    path = tmp_path / "edited.yml"
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.mark.parametrize("edit, key", [
    (lambda c: c["dataset"].update(name="Custom3D"), "dataset.name"),
    (lambda c: c["model"].update(name="KPFCNN"), "model.name"),
    (lambda c: c["model"].update(in_channels=7), "model.in_channels"),
    (lambda c: c["model"]["augment"].update(recenter={"dim": [2]}), "model.augment.recenter"),
    (lambda c: c["model"]["augment"]["normalize"]["points"].update(method="sphere"),
     "model.augment.normalize.points.method"),
    (lambda c: c["model"].update(num_layers=4), "model.sub_sampling_ratio"),
    (lambda c: c["model"].update(num_points=2**21), "model.num_points"),
    (lambda c: c["model"].update(dim_output=[15, 64, 128, 256, 512]), "model.dim_output"),
    (lambda c: c["model"].update(num_classes=9), "model.num_classes"),
])
def test_a_config_pcss_cannot_represent_is_refused_naming_the_key(edit, key, tmp_path, capsys):
    checkpoint = tmp_path / "ckpt.pth"
    checkpoint.write_bytes(b"not read: the config is refused first")
    model = tmp_path / "out.safetensors"
    code = main(["import-model", "open3d-ml", str(checkpoint), "--config", str(_config(tmp_path, edit)), str(model)])
    err = capsys.readouterr().err
    assert code == 2 and key in err and str(tmp_path / "edited.yml") in err, err
    assert not model.exists() and not model.with_suffix(".json").exists()


def test_a_checkpoint_of_another_network_and_outputs_over_inputs_are_refused(tmp_path, capsys):
    from pcss.points.randlanet import RandLANet

    checkpoint = tmp_path / "kitti.pth"     # xyz only: fc0 takes 3 channels, Toronto-3D's config feeds 6
    torch.save({"model_state_dict": {"fc0.weight": torch.zeros(8, 3)}}, checkpoint)
    model = tmp_path / "out.safetensors"
    assert main(["import-model", "open3d-ml", str(checkpoint), "--config", "randlanet_toronto3d", str(model)]) == 2
    assert "takes 3 input channels (fc0.weight)" in capsys.readouterr().err and not model.exists()

    state = {f"w{i}": v for i, v in enumerate(RandLANet(6, 9).state_dict().values())}   # 9 classes, not 8
    torch.save(state, checkpoint)
    assert main(["import-model", "open3d-ml", str(checkpoint), "--config", "randlanet_toronto3d", str(model)]) == 2
    assert "its weights do not fit the RandLA-Net randlanet_toronto3d describes" in capsys.readouterr().err

    config = _config(tmp_path, lambda c: None)
    clash = tmp_path / "edited.safetensors"          # its sidecar, edited.json, would not replace the config
    config.rename(tmp_path / "edited.json")          # ... unless the config is named so (YAML reads JSON names too)
    assert main(["import-model", "open3d-ml", str(checkpoint), "--config", str(tmp_path / "edited.json"),
                 str(clash)]) == 2
    assert "the output is the input" in capsys.readouterr().err
