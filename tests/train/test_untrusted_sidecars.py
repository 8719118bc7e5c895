"""The files of a torch model are input (issue 24): the safetensors header and the sidecar are
bounded before they are parsed, the weights are checked against the architecture on the meta
device, and every refusal is a ModelFileError (a ConfigError: ``pcss: error:``, exit 2) naming
the file and the key. The stages' own sidecars: tests/points and tests/range."""

from __future__ import annotations

import argparse
import dataclasses
import json
import struct

import pytest
import torch

from pcss.cli import _run
from pcss.errors import ConfigError
from pcss.schema import JSON_MAX_BYTES, load_schema
from pcss.train import ModelFileError, TrainConfig, load_weights, save_weights
from pcss.train.model_files import weights_header
from pcss.train.sidecars import check_neighbourhood, check_weights_fit, sidecar_schema


def _net(width: int = 4) -> torch.nn.Module:
    return torch.nn.Sequential(torch.nn.Linear(3, width), torch.nn.BatchNorm1d(width))


def _saved(tmp_path, width: int = 4):
    return save_weights(tmp_path / "model.safetensors", _net(width).state_dict(), {"kind": "toy"})


def _with_header(path, header: bytes):
    path.write_bytes(struct.pack("<Q", len(header)) + header + b"\0" * 16)
    return path


def test_a_deeply_nested_safetensors_header_is_refused_naming_the_file(tmp_path):
    """json.loads raised RecursionError on this."""
    path = _saved(tmp_path)
    _with_header(path, b'{"w": {"dtype": "F32", "shape": ' + b"[" * 100_000 + b"]" * 100_000 + b"}}")
    with pytest.raises(ModelFileError, match=r"model\.safetensors: not a safetensors file.* nested 100002 levels "
                                             r"deep \(at w/shape/0\)"):
        load_weights(path)


def test_the_header_gives_each_tensors_shape_or_is_refused(tmp_path):
    path = _saved(tmp_path)
    assert weights_header(path) == {"0.weight": (4, 3), "0.bias": (4,), "1.weight": (4,), "1.bias": (4,),
                                    "1.running_mean": (4,), "1.running_var": (4,), "1.num_batches_tracked": ()}
    _with_header(path, json.dumps({"w": {"dtype": "F32", "shape": [-1], "data_offsets": [0, 4]}}).encode())
    with pytest.raises(ModelFileError, match=r"model\.safetensors: not a safetensors file \(tensor 'w' has no shape"):
        weights_header(path)


def test_a_deeply_nested_sidecar_is_refused_naming_the_key(tmp_path):
    path = _saved(tmp_path)
    side = path.with_suffix(".json")
    side.write_text(side.read_text().replace('"kind": "toy"', '"kind": {"of": ' + "[" * 50_000 + "]" * 50_000 + "}"))
    with pytest.raises(ModelFileError, match=r"model\.json: not a readable model sidecar: JSON nested .* \(at kind/of/0"):
        load_weights(path)


def test_an_oversized_sidecar_is_refused_without_reading_it_all(tmp_path):
    path = _saved(tmp_path)
    side = path.with_suffix(".json")
    doc = json.loads(side.read_text())
    side.write_text(json.dumps({**doc, "notes": "x" * (JSON_MAX_BYTES + 10)}))
    with pytest.raises(ModelFileError, match=r"model\.json: not a readable model sidecar: .* bytes of JSON, more than"):
        load_weights(path)


def test_a_model_file_error_reaches_the_user_as_pcss_error(capsys):
    def run(_args):
        raise ModelFileError("m.json (the sidecar of m.safetensors) is invalid:\n  at sampling/k: 0 is less than 1")

    assert issubclass(ModelFileError, ConfigError) and issubclass(ModelFileError, ValueError)
    assert _run(argparse.Namespace(run=run)) == 2
    assert capsys.readouterr().err.startswith("pcss: error: m.json (the sidecar of m.safetensors) is invalid")


def test_the_weights_are_checked_against_the_architecture_on_the_meta_device(tmp_path):
    path = _saved(tmp_path, width=4)
    devices = []

    def build(arch):
        devices.append(torch.empty(0).device.type)
        return _net(arch["width"])

    check_weights_fit(path, build, {"width": 4}, weights_header(path))
    with pytest.raises(ModelFileError, match=r"model\.safetensors: the weights do not fit the architecture its sidecar "
                                             r"model\.json describes \(\{'width': 5\}\): 6 tensor\(s\) of another "
                                             r"shape: 0\.weight \[4, 3\] \(the network's \[5, 3\]\)"):
        check_weights_fit(path, build, {"width": 5}, weights_header(path))
    assert devices == ["meta", "meta"]
    with pytest.raises(ModelFileError, match=r"model\.json: its architecture \{'width': -1\} cannot be built"):
        check_weights_fit(path, build, {"width": -1}, weights_header(path))


@pytest.mark.parametrize("spec, words", [("k100-d0.5", None), ("k20000-d0.5", "10000 neighbours"),
                                         ("r0.5-50", "20 m"), ("k0-d1", "count >= 1"), ("bogus", "cannot read")])
def test_a_models_neighbourhood_must_read_and_stay_bounded(spec, words):
    if words is None:
        check_neighbourhood(spec, "neighbourhood")
        return
    with pytest.raises(ValueError, match=f"^feature_spec: .*{words}"):
        check_neighbourhood(spec, "feature_spec")


def test_every_training_setting_is_in_the_sidecar_schema():
    """Every setting is known; those added after models were published (Superpoint Graph's step
    schedule and element-wise clipping) are optional, so that those models still load."""
    training = load_schema("torch_model")["properties"]["training"]
    fields = {f.name for f in dataclasses.fields(TrainConfig)}
    assert set(training["properties"]) == fields
    assert set(training["required"]) == fields - {"lr_steps", "grad_clip_value"}


def test_a_kinds_schema_adds_its_keys_to_every_torch_models():
    merged = sidecar_schema("point_model")
    assert {"weights_sha256", "training", "sampling", "columns"} <= set(merged["properties"])
    assert {"weights_sha256", "sampling"} <= set(merged["required"]) and merged["additionalProperties"] is False
    assert merged["properties"]["kind"] == {"const": "point network"}
