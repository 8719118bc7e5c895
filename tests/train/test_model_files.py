"""save_weights / load_weights: a round trip, and files that are refused without executing anything."""

from __future__ import annotations

import json
import pickle

import pytest
import torch

import pcss
from pcss.train import ModelFileError, load_weights, save_weights


class _Plant:
    """Unpickling this creates a file (as any pickle can run code): a stand-in for an attack."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _state():
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Conv2d(2, 4, 3), torch.nn.BatchNorm2d(4))
    return net.state_dict()


def test_round_trip_keeps_tensors_and_sidecar(tmp_path):
    state = _state()
    path = save_weights(tmp_path / "m" / "model.safetensors", state,
                        {"architecture": "unet", "bands": ["x", "y", "range"], "mean": [0.5, float("nan")]})
    assert path == tmp_path / "m" / "model.safetensors" and (tmp_path / "m" / "model.json").is_file()

    loaded, side = load_weights(path)
    assert loaded.keys() == state.keys()
    assert all(torch.equal(loaded[k], state[k]) and loaded[k].dtype == state[k].dtype for k in state)
    assert side["architecture"] == "unet" and side["bands"] == ["x", "y", "range"]
    assert side["mean"] == [0.5, None]
    assert side["format"] == "pcss-torch-model" and side["format_version"] == 1
    assert side["pcss_version"] == pcss.__version__ and side["torch_version"] == torch.__version__
    assert sorted(p.name for p in path.parent.iterdir()) == ["model.json", "model.safetensors"]


def test_tied_weights_are_saved(tmp_path):
    shared = torch.arange(6.0)
    loaded, _ = load_weights(save_weights(tmp_path / "t.safetensors", {"a": shared, "b": shared[:3]}, {}))
    assert torch.equal(loaded["a"], shared) and torch.equal(loaded["b"], shared[:3])


def test_a_pickle_renamed_safetensors_is_refused_and_runs_nothing(tmp_path):
    # the crafted pickle does create a file when unpickled ...
    probe = tmp_path / "probe"
    pickle.loads(pickle.dumps(_Plant(probe))).close()
    assert probe.exists()

    # ... but not when given to load_weights, even with a good sidecar beside it
    marker = tmp_path / "created"
    path = tmp_path / "model.safetensors"
    save_weights(path, _state(), {})
    path.write_bytes(pickle.dumps(_Plant(marker)))
    with pytest.raises(ModelFileError, match=r"model\.safetensors: not a safetensors file.*pickle"):
        load_weights(path)
    assert not marker.exists()


def test_a_torch_save_archive_renamed_safetensors_is_refused(tmp_path):
    path = tmp_path / "model.safetensors"
    torch.save(_state(), path)
    with pytest.raises(ModelFileError, match=r"model\.safetensors: not a safetensors file.*torch\.save"):
        load_weights(path)


def test_missing_or_damaged_files_are_named(tmp_path):
    path = save_weights(tmp_path / "model.safetensors", _state(), {})
    side = tmp_path / "model.json"
    good = side.read_text()

    side.write_text("{not json")
    with pytest.raises(ModelFileError, match=r"model\.json: not a readable model sidecar"):
        load_weights(path)
    side.write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(ModelFileError, match=r"model\.json: not a pcss torch model sidecar"):
        load_weights(path)
    side.write_text(good.replace('"format_version": 1', '"format_version": 9'))
    with pytest.raises(ModelFileError, match="newer than this pcss"):
        load_weights(path)
    side.unlink()
    with pytest.raises(ModelFileError, match=r"model\.json: the sidecar of model\.safetensors is missing"):
        load_weights(path)

    side.write_text(good)
    save_weights(tmp_path / "other.safetensors", {"w": torch.ones(3)}, {})
    path.write_bytes((tmp_path / "other.safetensors").read_bytes())
    with pytest.raises(ModelFileError, match="SHA-256 differs"):
        load_weights(path)

    path.write_bytes(path.read_bytes()[:40])
    with pytest.raises(ModelFileError, match=r"model\.safetensors: not a safetensors file"):
        load_weights(path)
    with pytest.raises(ModelFileError, match="no such model file"):
        load_weights(tmp_path / "absent.safetensors")


def test_save_refusals(tmp_path):
    with pytest.raises(ValueError, match=r"ends in \.safetensors"):
        save_weights(tmp_path / "model.pt", _state(), {})
    with pytest.raises(ValueError, match="format"):
        save_weights(tmp_path / "model.safetensors", _state(), {"format": "mine"})
    assert not list(tmp_path.iterdir())


def test_a_crafted_checkpoint_is_refused_and_runs_nothing(tmp_path):
    from pcss.train.checkpoint import load_checkpoint

    marker = tmp_path / "created"
    (tmp_path / "last.pt").write_bytes(pickle.dumps({"format": "pcss-train-checkpoint", "x": _Plant(marker)},
                                                  protocol=2))
    with pytest.raises(ModelFileError, match=r"last\.pt: not a readable training checkpoint"):
        load_checkpoint(tmp_path / "last.pt", {})
    assert not marker.exists()
