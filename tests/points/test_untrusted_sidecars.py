"""A point network's sidecar is input (issue 24): every key is known, typed and bounded, and the
weights must fit the architecture it describes, before anything is allocated. A bad sidecar is a
ModelFileError naming the file and the key, never a traceback, a MemoryError or an endless pass."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss.cli import main
from pcss.io.canonical import with_metadata
from pcss.points.jobs import load_point_model, train_randlanet

CLASSES = ["ground", "facade"]


def _split(root, n=1500, seed=0):
    """One tile of a subset split (the ranking stage's layout): ground and a facade, RGB, one feature."""
    rng = np.random.default_rng(seed)
    facade = rng.random(n) < 0.4
    xyz = np.column_stack([rng.uniform(0, 20, n), np.where(facade, 5.0, rng.uniform(-3, 5, n)),
                           np.where(facade, rng.uniform(0, 4, n), rng.normal(0, 0.02, n))])
    rgb = np.where(facade[:, None], 200.0, 90.0) + rng.normal(0, 10, (n, 3))
    table = pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                      **{c: rgb[:, i].astype(np.float32) for i, c in enumerate("rgb")},
                      "verticality_k100": facade.astype(np.float32), "class": facade.astype(np.int64),
                      "core": np.ones(n, bool)})
    root.mkdir(parents=True)
    pq.write_table(with_metadata(table, {"class_names": CLASSES, "offset": [10.0, 20.0, 0.0]}), root / "0.parquet")
    (root / "manifest.json").write_text(json.dumps({"subset": "T1", "tiles": [{"table": str(root / "0.parquet")}]}))
    return root


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """A tiny RandLA-Net trained by the stage's own job: its sidecar is the current writer's."""
    out = tmp_path_factory.mktemp("model")
    settings = {"subset": "T1", "subset_label": "T_1", "neighbourhood": "k100-d0.5",
                "network_options": {"dims": [4, 8], "feature_dim": 4, "bn_momentum": 0.1},
                "sampling": {"num_points": 256, "k": 4, "ratios": [4, 2], "grid": 0.2},
                "training": {"epochs": 1, "steps_per_epoch": 1, "batch_size": 1, "optimizer": "adam", "lr": 0.01,
                             "threads": 1},
                "class_weights": "inverse_frequency", "class_weight_eps": 0.02, "val_fraction": 0.2,
                "val_buffer": 0.5, "seed": 0}
    train_randlanet([_split(out / "train")], out / "m.safetensors", settings, checkpoints=out / "ck",
                    dataset="street", progress=False)
    return out / "m.safetensors"


def test_the_writers_sidecar_loads(model):
    net, sidecar = load_point_model(model)
    assert net.in_channels == 7 and sidecar["sampling"]["num_points"] == 256


def _set(*keys_value):
    *keys, value = keys_value

    def change(side):
        node = side
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
    return change


@pytest.mark.parametrize("change, words", [
    (_set("sampling", "workers_per_gpu", 2), ["sampling", "workers_per_gpu"]),      # was a TypeError
    (_set("sampling", "num_points", 10**12), ["sampling/num_points"]),              # was a MemoryError
    (_set("sampling", "grid", 0), ["sampling/grid"]),
    (_set("sampling", "threshold", 10**9), ["sampling/threshold"]),                 # the pass never ended
    (_set("sampling", "k", 4.0), ["sampling/k"]),                                   # an integer written as one
    (_set("sampling", "smoothing", math.nan), ["sampling/smoothing"]),
    (lambda side: side["sampling"].update(num_points=2**20, inference_batch=16), ["num_points", "inference_batch"]),
    (_set("sampling", "ratios", [4, 2, 2]), ["sampling/ratios", "architecture/dims"]),
    (_set("sampling", "num_points", 8), ["sampling/num_points", "k = 4"]),
    (_set("architecture", "dims", [[4], 8]), ["architecture/dims/0"]),
    (_set("architecture", "in_channels", 8), ["architecture/in_channels", "columns"]),
    (_set("architecture", "network", "pointnet"), ["architecture/network"]),
    (_set("class_names", ["ground"]), ["architecture/n_classes", "class_names"]),
    (_set("feature_scaling", "columns", ["r", "g", "b", "x"]), ["feature_scaling/columns"]),
    (_set("neighbourhood", "k1000000000-d0.5"), ["neighbourhood", "10000"]),
    (_set("offset", [0, 0]), ["offset"]),
    (lambda side: side.pop("columns"), ["'columns' is a required property"]),
    (lambda side: side.update(val_source="0.1 of the frames"), ["val_source"]),
])
def test_a_bad_sidecar_is_refused_naming_the_file_and_the_key(model, sidecar_edits, change, words):
    sidecar_edits.refused(load_point_model, sidecar_edits.edited(model, change), *words)


def test_weights_of_another_architecture_are_refused_as_such(model, sidecar_edits):
    message = sidecar_edits.refused(load_point_model, sidecar_edits.edited(model, _set("architecture", "dims", [4, 16])),
                                    "the weights do not fit the architecture")
    assert "of another shape" in message and "(the network's [8" in message


def test_a_deeply_nested_sidecar_names_where(model, sidecar_edits):
    text = model.with_suffix(".json").read_text().replace('"grid": 0.2', '"grid": ' + "[" * 5000 + "]" * 5000)
    sidecar_edits.refused(load_point_model, sidecar_edits.copy(model, text), "sampling/grid", "nested")


def test_pcss_predict_says_what_is_wrong_in_the_sidecar(model, sidecar_edits, tmp_path, capsys):
    """The garbled in_channels was reported as 'the weights do not fit the sidecar's architecture'."""
    path = sidecar_edits.edited(model, _set("architecture", "in_channels", 9))
    code = main(["predict", str(path), str(tmp_path / "in.las"), str(tmp_path / "out.las")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"pcss: error: {path.with_suffix('.json')}"), err
    assert "architecture/in_channels" in err and "do not fit" not in err and "Traceback" not in err


def test_random_sidecar_mutations_load_or_are_refused_naming_the_key(model, sidecar_edits):
    """Wrong types, huge / zero / negative numbers, unknown, missing and deeply nested keys: either
    the sidecar still holds a usable model, or a ModelFileError names the file and the key."""
    refused = sidecar_edits.fuzz(load_point_model, model, seed=24, trials=150,
                                 usable=lambda net, side: net.in_channels == 3 + len(side["columns"]))
    assert refused > 100


def _limits(schema: dict) -> dict:
    keys = ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum", "maxItems")
    limits = {k: schema[k] for k in keys if k in schema}
    return {**limits, "items": _limits(schema["items"])} if "items" in schema else limits


def test_the_points_config_cannot_train_a_model_the_loader_refuses():
    from pcss.schema import load_schema

    config, sidecar = load_schema("points")["properties"], load_schema("point_model")["properties"]
    for part, own in (("sampling", config["sampling"]), ("architecture", config["networks"]["properties"]["randlanet"])):
        for key, limits in own["properties"].items():
            assert _limits(limits) == _limits(sidecar[part]["properties"][key]), (part, key)
