"""A range-image network's sidecar is input (issue 24): known keys, typed and bounded, statistics
for every band, weights that fit the architecture, before anything is allocated; a classic model
handed to the range loader is named as one. Refusals are ModelFileErrors naming the file and key."""

from __future__ import annotations

import pytest

from pcss.cli import main
from pcss.range.evaluation import load_range_model
from pcss.range.images import label_codes, write_images
from pcss.range.projection import SphericalProjection
from pcss.range.training import train_network

SPEC = "m20-d0.5"   # tiny_frames' feature spec (conftest.py)


@pytest.fixture(scope="module")
def model(tiny_frames, tmp_path_factory):
    """A tiny U-Net trained by the stage's own job on 64 x 128 images: the current writer's sidecar."""
    out = tmp_path_factory.mktemp("range_model")
    proj = SphericalProjection(64, 128, **tiny_frames["dataset"].projection)
    manifest = out / "images" / "manifest.json"
    write_images(tiny_frames["train"], manifest, proj, spec=SPEC, label_codes=label_codes(tiny_frames["dataset"]),
                 progress=False)
    settings = {"network": "unet", "network_options": {"base_channels": 2}, "bands": ["x", "y", "z", "planarity"],
                "setting": "w128", "setting_label": "tiny", "loss": "cross_entropy", "class_weights": "none",
                "training": {"epochs": 1, "steps_per_epoch": 1, "batch_size": 1, "optimizer": "adam", "threads": 1},
                "normalisation": "train", "augment": {}, "val_fraction": 0.34, "val_gap": 0, "seed": 0}
    train_network([manifest], None, out / "unet.safetensors", settings, checkpoints=out / "ck",
                  dataset="synthetic_frames", progress=False)
    return out / "unet.safetensors"


def test_the_writers_sidecar_loads(model):
    net, sidecar = load_range_model(model)
    assert sidecar["architecture"]["in_channels"] == 5 and sidecar["normalisation"]["stats"]


def _stats(side):
    return side["normalisation"]["stats"]


def _drop_band_statistics(side):
    stats = _stats(side)
    keep = [i for i, n in enumerate(stats["names"]) if n != "planarity"]
    for key in ("names", "count", "mean", "std", "m2"):
        stats[key] = [stats[key][i] for i in keep]


@pytest.mark.parametrize("change, words", [
    (lambda side: side.pop("architecture"), ["'architecture' is a required property"]),
    (lambda side: side["architecture"].update(base_channels=10**6), ["architecture/base_channels"]),
    (lambda side: side["architecture"].update(base_channels=2.0), ["architecture/base_channels"]),
    (lambda side: side["architecture"].update(crf_iterations=3), ["architecture", "crf_iterations"]),
    (lambda side: side.update(label_codes=side["label_codes"][:3]), ["label_codes", "class_names"]),
    (_drop_band_statistics, ["normalisation/stats", "planarity"]),
    (lambda side: _stats(side).update(mean=_stats(side)["mean"][:2]), ["normalisation/stats/mean"]),
    (lambda side: side["normalisation"].update(stats=None), ["normalisation/stats", "train"]),
    (lambda side: side["projection"].update(width=10**6), ["projection/width"]),
    (lambda side: side["projection"].update(height=256, width=8192 * 2), ["projection/width"]),
    (lambda side: side["projection"].update(fov_up=-30.0), ["projection/fov_down", "fov_up"]),
    (lambda side: side["projection"].pop("fov_up"), ["projection", "'fov_up' is a required property"]),
    (lambda side: side.update(projection={"kind": "sensor", "height": 64, "width": 128, "rings": 64, "columns": 2048}),
     ["sensor_grid", "rings"]),
    (lambda side: side.update(bands=["x", "y", "z", "planarity", "linearity"]), ["architecture/in_channels"]),
    (lambda side: side.update(bands=["x", "y", "z", "flatness"]), ["bands/3"]),
    (lambda side: side.update(feature_spec="m100000-d0.5"), ["feature_spec", "10000"]),
    (lambda side: side.update(postprocess={"k": 10**9}), ["postprocess/k"]),
    (lambda side: side.update(mask_band=False), ["mask_band"]),
    # a .label keeps the semantic id in its low 16 bits, and each class has its own raw id
    (lambda side: side["label_codes"].__setitem__(0, 70000), ["label_codes/0", "65535"]),
    (lambda side: side["label_codes"].__setitem__(1, side["label_codes"][0]), ["label_codes", "non-unique"]),
    (lambda side: _stats(side)["std"].__setitem__(0, -1.0), ["normalisation/stats/std/0"]),
    (lambda side: _stats(side)["m2"].__setitem__(0, -1.0), ["normalisation/stats/m2/0"]),
    (lambda side: _stats(side).update(count=[0] * len(_stats(side)["count"])), ["normalisation/stats/count",
                                                                               "no training pixel"]),
    (lambda side: side["class_weights"].update(weights=[1.0]), ["class_weights/weights", "class_names"]),
    (lambda side: side["class_weights"].update(pixel_counts=[5] * 40), ["class_weights/pixel_counts", "class_names"]),
    (lambda side: side["class_weights"]["weights"].__setitem__(0, -2.0), ["class_weights/weights/0"]),
])
def test_a_bad_sidecar_is_refused_naming_the_file_and_the_key(model, sidecar_edits, change, words):
    sidecar_edits.refused(load_range_model, sidecar_edits.edited(model, change), *words)


def test_weights_of_another_width_are_refused_as_such(model, sidecar_edits):
    path = sidecar_edits.edited(model, lambda side: side["architecture"].update(base_channels=4))
    sidecar_edits.refused(load_range_model, path, "the weights do not fit the architecture", "of another shape")


def test_a_deeply_nested_sidecar_names_where(model, sidecar_edits):
    text = model.with_suffix(".json").read_text()
    text = text.replace('"feature_spec": "m20-d0.5"', '"feature_spec": ' + "[" * 5000 + "]" * 5000)
    sidecar_edits.refused(load_range_model, sidecar_edits.copy(model, text), "feature_spec", "nested")


@pytest.fixture
def classic_model(tmp_path):
    """A classic model file as the workflow's train rule writes them (a scikit-learn pipeline)."""
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
    from sklearn.pipeline import make_pipeline

    from pcss.classic.model_io import save_model

    lda = make_pipeline(LinearDiscriminantAnalysis()).fit([[0, 0], [1, 1], [0, 1], [1, 0.5]], [0, 1, 0, 1])
    return save_model(tmp_path / "lda.pcssmodel", lda, ["planarity_r1", "height"], ["a", "b"])


def test_a_classic_model_given_to_the_range_loader_is_named_as_one(classic_model, sidecar_edits):
    message = sidecar_edits.refused(load_range_model, classic_model, "pcss classic model", "pcss predict")
    assert "torch.save" not in message


def test_pcss_label_frames_names_a_classic_model(classic_model, tiny_frames, tmp_path, capsys):
    scan = sorted((tiny_frames["root"] / "raw" / "sequences" / "01" / "velodyne").glob("*.bin"))[0]
    code = main(["label-frames", str(classic_model), str(scan), str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"pcss: error: {classic_model}: "), err
    assert "pcss predict" in err and "torch.save" not in err and "Traceback" not in err


def test_random_sidecar_mutations_load_or_are_refused_naming_the_key(model, sidecar_edits):
    """As the points' test: either a usable model or a ModelFileError naming the file and the key."""
    refused = sidecar_edits.fuzz(load_range_model, model, seed=3, trials=150,
                                 usable=lambda net, side: net.in_channels == len(side["bands"]) + 1)
    assert refused > 100


def test_the_range_config_cannot_train_a_model_the_loader_refuses():
    from pcss.schema import load_schema

    config, sidecar = load_schema("range"), load_schema("range_model")["properties"]
    network = config["$defs"]["squeezesegv2"]["properties"]
    for key in ("base_channels", "crf_iterations"):
        assert network[key]["maximum"] == sidecar["architecture"]["properties"][key]["maximum"], key
    height = config["properties"]["experiments"]["additionalProperties"]["properties"]["height"]
    assert height["maximum"] == sidecar["projection"]["properties"]["height"]["maximum"]
