"""The Chapter 3 stage end to end on tiny synthetic frames: images, training, point metrics,
labelling raw scans; and the grid a config describes."""

import json

import numpy as np
import pytest
import torch
import yaml

from pcss.errors import ConfigError
from pcss.io.kitti import read_kitti
from pcss.range.data import RangeImages, augment
from pcss.range.frames import load_frame, make_frame
from pcss.range.evaluation import evaluate_network, load_range_model
from pcss.range.images import label_codes, read_images, write_images
from pcss.range.scans import label_scan
from pcss.range.training import train_network
from pcss.range.plan import RangePlan
from pcss.range.projection import SphericalProjection
from pcss.results.metrics import read_metrics
from pcss.workflow import validate_config

SPEC = "m20-d0.5"   # the tiny_frames fixture's feature spec (tests/range/conftest.py)

WIDTH = 256
KNN = {"use": "knn", "k": 5, "window": 5, "sigma": 1.0, "cutoff": 1.0}


def _settings(network="unet", **over):
    s = {"network": network, "network_options": {"base_channels": 4},
         "bands": ["x", "y", "z", "range", "linearity", "planarity", "sphericity"],
         "setting": f"w{WIDTH}-m20-custom", "setting_label": "tiny",
         "training": {"epochs": 16, "steps_per_epoch": 12, "batch_size": 2, "lr": 0.01, "optimizer": "adam",
                      "seed": 1, "threads": 1},
         "loss": "cross_entropy", "class_weights": "median_frequency", "normalisation": "train",
         "augment": {"flip": True, "rotate": True}, "val_fraction": 0.34, "val_gap": 0, "seed": 1}
    s.update(over)
    return s


def make_images(tiny_frames, out):
    """The frames' range images at 64 x WIDTH: {split: manifest path}."""
    proj = SphericalProjection(64, WIDTH, **tiny_frames["dataset"].projection)
    codes = label_codes(tiny_frames["dataset"])
    return {split: write_images(tiny_frames[split], out / split / "manifest.json", proj, spec=SPEC,
                                label_codes=codes, progress=False) and out / split / "manifest.json"
            for split in ("train", "test")}


@pytest.fixture(scope="module")
def images(tiny_frames, tmp_path_factory):
    return make_images(tiny_frames, tmp_path_factory.mktemp("images"))


@pytest.fixture(scope="module")
def trained(images, tmp_path_factory):
    out = tmp_path_factory.mktemp("model")
    info = train_network([images["train"]], None, out / "unet.safetensors", _settings(),
                         checkpoints=out / "ck", dataset="synthetic_frames", progress=False)
    return out / "unet.safetensors", info


def test_images_manifest_counts_every_frame_and_labelled_pixel(images):
    doc = read_images(images["train"])
    assert len(doc["frames"]) == 3 and doc["spec"] == SPEC
    frame = load_frame(doc["dir"] / doc["frames"][0]["file"])
    assert sum(doc["frames"][0]["class_pixels"]) == int(np.count_nonzero(frame.labels >= 0))
    assert doc["label_codes"][:3] == [1, 2, 3]           # road, road_marking, natural


def test_training_lowers_the_loss_and_beats_the_majority_class(trained, images, tmp_path):
    model_path, info = trained
    history = json.loads(model_path.with_name("unet.history.json").read_text())
    losses = [e["train_loss"] for e in history["epochs"]]
    assert losses[-1] < 0.8 * losses[0], losses       # 0.165 +- 0.030 (threshold_spread.py range_stage)
    assert info["train_frames"] == 2 and info["val_frames"] == 1      # whole frames held back
    # one sequence: the last frame validates, as a block (a gap of 0: three frames have no room)
    assert info["validation"]["mode"] == "contiguous block" and info["validation"]["frames"] == ["00_000002"]
    doc = evaluate_network(model_path, images["test"], tmp_path / "m.json", tmp_path / "f.npz",
                           {"postprocess": KNN, "network_label": "U-Net", "figure_frames": 1},
                           split="test", dataset="synthetic_frames", progress=False)
    support = np.array([doc["per_class"][c]["support"] for c in doc["class_names"]])
    # benchmarks/threshold_spread.py range_stage (6 training seeds; the training pins 1 thread, so
    # 2 threads repeat it): OA minus the majority class's share (0.33) 0.500 +- 0.052, 0.410-0.557;
    # 0.1 lies 7.7 sd below (a constant labelling cannot beat the majority's share). With one
    # frame held out for validation, 5 epochs gave 0.136 +- 0.067 (0.01 only 1.9 sd away), 10
    # epochs 0.403 +- 0.110: 16 epochs of 12 steps here.
    assert doc["overall_accuracy"] > support.max() / support.sum() + 0.1
    # every labelled point of the split is scored, hidden ones included
    frames = [load_frame(p) for p in sorted((images["test"].parent).glob("*.npz"))]
    assert doc["points"] == sum(int(np.count_nonzero((f.point_class >= 0) & (f.rows >= 0))) for f in frames)
    assert doc["run"]["stage"] == "range" and doc["run"]["variant"] == f"w{WIDTH}-m20-custom"
    with np.load(tmp_path / "f.npz") as z:
        assert z["frame0/pred"].shape == frames[0].point_class.shape


@pytest.mark.parametrize("network, options, loss, weights", [
    ("squeezesegv2", {"crf": True}, "focal", "median_frequency"),
    ("pointseg", {}, "cross_entropy", "median_frequency"),
    ("salsanext", {}, "cross_entropy+lovasz", "inverse_frequency")])
def test_the_baselines_train_in_the_same_loop_with_their_own_loss(network, options, loss, weights, images,
                                                                   tiny_frames, tmp_path):
    settings = _settings(network, loss=loss, class_weights=weights,
                         network_options={"base_channels": 8, **options})
    settings["training"] = {**settings["training"], "epochs": 3, "steps_per_epoch": 10}
    info = train_network([images["train"]], None, tmp_path / f"{network}.safetensors", settings,
                         checkpoints=tmp_path / "ck", dataset="synthetic_frames", progress=False)
    assert info["loss"] == loss and info["class_weights"]["formula"] == weights
    assert info["architecture"]["network"] == network
    losses = [e["train_loss"] for e in json.loads((tmp_path / f"{network}.history.json").read_text())["epochs"]]
    assert losses[-1] < losses[0], losses
    model, sidecar = load_range_model(tmp_path / f"{network}.safetensors")
    assert type(model).__name__.lower() == network and sidecar["loss"] == loss
    assert (getattr(model, "crf", None) is not None) == bool(options.get("crf"))
    scan = sorted((tiny_frames["root"] / "raw" / "sequences" / "01" / "velodyne").glob("*.bin"))[0]
    n, seen = label_scan(model, sidecar, scan, tmp_path / "a.label", codes="raw")    # pcss label-frames
    assert np.fromfile(tmp_path / "a.label", np.uint32).size == n == read_kitti(scan).num_rows and seen > 0


def test_point_metrics_of_a_constant_prediction_are_the_truth_counts(trained, images, tmp_path):
    """A network whose last layer says class 2 everywhere: the confusion matrix is column 2 =
    every labelled, projected point's true class count (KNN cannot change a constant image)."""
    model_path, _ = trained
    model, sidecar = load_range_model(model_path)
    state = model.state_dict()
    last = [k for k in state if k.endswith("weight") and state[k].ndim == 4 and state[k].shape[0] == 10][-1]
    state[last].zero_()
    bias = last.replace("weight", "bias")
    if bias in state:
        state[bias].zero_()
        state[bias][2] = 1.0
    else:   # a bias-free head: a constant input channel is not available, so skip
        pytest.skip("the network's last conv has no bias")
    from pcss.train import save_weights
    from pcss.train.model_files import RESERVED
    save_weights(tmp_path / "const.safetensors", state, {k: v for k, v in sidecar.items() if k not in RESERVED})
    evaluate_network(tmp_path / "const.safetensors", images["test"], tmp_path / "m.json",
                           tmp_path / "f.npz", {"postprocess": KNN, "network_label": "c", "figure_frames": 0},
                           split="test", dataset="synthetic_frames", progress=False)
    truth = np.zeros(10, np.int64)
    for p in sorted(images["test"].parent.glob("*.npz")):
        f = load_frame(p)
        ok = (f.point_class >= 0) & (f.rows >= 0)
        truth += np.bincount(f.point_class[ok], minlength=10)
    cm = np.asarray(read_metrics(tmp_path / "m.json")["confusion_matrix"])
    expected = np.zeros((10, 10), np.int64)
    expected[:, 2] = truth
    np.testing.assert_array_equal(cm, expected)


def test_model_file_executes_nothing_and_holds_what_prediction_needs(trained):
    model_path, _ = trained
    sidecar = json.loads(model_path.with_suffix(".json").read_text())
    assert sidecar["format"] == "pcss-torch-model"
    for key in ("architecture", "bands", "normalisation", "projection", "feature_spec", "class_names"):
        assert sidecar[key], key
    assert model_path.read_bytes()[8:9] == b"{"          # a safetensors header, no pickle
    model, _ = load_range_model(model_path)
    assert isinstance(model, torch.nn.Module)


def test_label_scan_writes_one_label_per_point(trained, tiny_frames, tmp_path):
    model_path, _ = trained
    model, sidecar = load_range_model(model_path)
    scan = sorted((tiny_frames["root"] / "raw" / "sequences" / "01" / "velodyne").glob("*.bin"))[0]
    n, seen = label_scan(model, sidecar, scan, tmp_path / "a.label", codes="raw")
    labels = np.fromfile(tmp_path / "a.label", np.uint32)
    assert labels.size == n == read_kitti(scan).num_rows and 0 < seen <= n
    assert set(np.unique(labels)) <= set(sidecar["label_codes"]) | {0}
    truth = read_kitti(scan).column("label").to_numpy()
    assert np.mean(labels == truth) > np.bincount(truth).max() / truth.size     # beats the majority


def test_augmentation_equals_projecting_the_moved_points(tiny_frames):
    """Rolling the columns by s = rotating the points by -2 pi s / W about z (x, y bands
    rotated with them); mirroring the columns = y -> -y."""
    from pcss.io.parquet import read_parquet
    from pcss.features.sets import read_feature_manifest

    _, tiles = read_feature_manifest(tiny_frames["train"])
    tile = read_parquet(tiles[0])
    proj = SphericalProjection(64, WIDTH, **tiny_frames["dataset"].projection)
    names = ["x", "y", "z"]
    frame = make_frame(tile, None, proj, None, names)

    class Fixed:
        def __init__(self, flip):
            self.flip = flip

        def random(self):
            return 0.0 if self.flip else 1.0

    shift = 37
    rng = type("R", (), {"random": lambda self: 0.0, "integers": lambda self, a, b: shift})()
    img, lab, mask = augment(frame.bands, frame.labels, frame.mask, names, rng, flip=False, rotate=True)
    angle = 2 * np.pi * shift / WIDTH
    c, s = np.cos(angle), np.sin(angle)
    x, y = tile.column("x").to_numpy(), tile.column("y").to_numpy()
    moved = tile.set_column(0, "x", __import__("pyarrow").array(c * x + s * y)) \
                .set_column(1, "y", __import__("pyarrow").array(-s * x + c * y))
    expect = make_frame(moved, None, proj, None, names)
    agree = np.mean(lab[mask & expect.mask] == expect.labels[mask & expect.mask])
    assert np.mean(mask == expect.mask) > 0.97 and agree > 0.97
    both = mask & expect.mask
    assert np.median(np.abs(img[:2][:, both] - expect.bands[:2][:, both])) < 0.05
    img, lab, mask = augment(frame.bands, frame.labels, frame.mask, names, rng, flip=True, rotate=False)
    mirrored = tile.set_column(1, "y", __import__("pyarrow").array(-y))
    expect = make_frame(mirrored, None, proj, None, names)
    both = mask & expect.mask
    assert np.mean(mask == expect.mask) > 0.97
    assert np.median(np.abs(img[:2][:, both] - expect.bands[:2][:, both])) < 0.05


def test_dataset_items_are_the_same_for_the_same_epoch(images):
    doc = read_images(images["train"])
    paths = [doc["dir"] / e["file"] for e in doc["frames"]]
    data = RangeImages(paths, ["x", "y", "z"], None, {"flip": True, "rotate": True}, seed=3)
    data.set_epoch(2)
    a = data[0]
    data.set_epoch(5)
    data.set_epoch(2)
    b = data[0]
    assert torch.equal(a["inputs"], b["inputs"]) and torch.equal(a["target"], b["target"])
    assert a["inputs"].shape == (4, 64, WIDTH)                 # three bands and the mask


# --------------------------------------------------------------------------- the grid

def _config(text):
    from pathlib import Path
    base = yaml.safe_load((Path(__file__).resolve().parents[2] / "config" / "config.yaml").read_text())
    base.update(yaml.safe_load(text))
    return validate_config(base)


def test_thesis_grid_is_one_factor_sweeps_around_the_default():
    from pathlib import Path
    cfg = validate_config(yaml.safe_load((Path(__file__).resolve().parents[2] / "config" / "thesis.yaml").read_text()))
    plan = RangePlan(cfg)
    names = [s.name for s in plan.experiments["semanticposs"].settings]
    assert names == ["w1024-m50-features", "w512-m50-features", "w2048-m50-features", "w1024-m30-features",
                     "w1024-m70-features", "w1024-m50-xyz"]
    assert len(plan.train_cells()) == 2 * 6 * 7     # 2 datasets x 6 settings x the 6 networks + SqueezeSegV2 + CRF
    assert plan.loss_of("squeezesegv2") == {"loss": "focal", "class_weights": "median_frequency"}
    assert plan.loss_of("salsanext") == {"loss": "cross_entropy+lovasz", "class_weights": "inverse_frequency"}
    assert plan.loss_of("segunet3d") == {"loss": "cross_entropy", "class_weights": "median_frequency"}
    params = plan.train_params("semanticposs", "w2048-m50-features", "segunet3d")
    assert params["training"]["batch_size"] == 4 and params["training"]["lr"] == 0.001
    assert params["training"]["epochs"] == 20 and params["training"]["momentum"] == 0.9
    assert plan.experiments["rellis3d"].val == "val" and plan.experiments["rellis3d"].pixel_grid == "sensor"


def test_a_network_option_replaces_its_reference_loss():
    cfg = _config("{}")
    section = {**cfg["range"], "networks": {"salsanext": {"loss": "focal", "class_weights": "none"}, "unet": {}},
               "class_weights": "inverse_log"}
    plan = RangePlan({**cfg, "range": section})
    assert plan.loss_of("salsanext") == {"loss": "focal", "class_weights": "none"}
    assert plan.loss_of("unet") == {"loss": "cross_entropy", "class_weights": "inverse_log"}
    params = plan.train_params("synthetic_frames", "w512-m50-features", "salsanext")
    assert params["network_options"] == {} and params["loss"] == "focal"


@pytest.mark.parametrize("change, words", [
    ("{networks: {unet: {}, vgg: {}}}", "vgg"),
    ("{experiments: {synthetic_frames: {train: [train], test: train, default: {width: 512, segment: 50, bands: xyz}}}}",
     "may neither train"),
    ("{experiments: {synthetic_frames: {train: [train], test: test, default: {width: 512, segment: 30, bands: xyz}}}}",
     "m30-d0.5"),
    ("{batch_size: {1024: 8}}", "no batch size for width 512"),
    ("{training: {epochs: 0}}", "epochs"),
    ("{networks: {squeezesegv2: {base_channels: 5}}}", "networks/squeezesegv2: .*even base_channels"),
    ("{networks: {salsanext: {base_channels: 6}}}", "networks/salsanext: .*divisible by 4"),
    ("{networks: {squeezesegv2: {crf: true}}, experiments: {synthetic_frames: {train: [train], test: test, "
     "default: {width: 512, segment: 50, bands: [range, x, y, z]}}}}", "networks/squeezesegv2/crf: .*x, y, z"),
])
def test_bad_grids_are_refused_naming_the_key(change, words):
    cfg = _config("{}")
    section = {**cfg["range"], **yaml.safe_load(change)}
    with pytest.raises(ConfigError, match=words.replace("(", r"\(")):
        RangePlan({**cfg, "range": section})
