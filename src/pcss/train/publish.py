"""One way to train a stage's network into a model file, and one way to load it back.

Every torch stage (range images, point networks, and the next one) trains the same way:

    config = the stage's training settings + the job's threads
    seed torch, build the network from its architecture record, ``fit`` into the checkpoints folder
    the best epoch's weights + the stage's sidecar -> MODEL.safetensors / MODEL.json
    the history -> MODEL.history.json

``train_model`` does exactly that; the stage gives the data, the loss, the architecture record
(a dict that ``build`` turns into the network) and the keys only it knows. ``load_model`` reads
the pair back (executing nothing: safetensors + JSON), refusing a model of another stage, and a
sidecar or weights that do not hold what the stage's schema and checks say, before it builds
anything from them (``pcss.train.sidecars``).

The sidecar's training record (``training``, ``best_epoch``, ``best_val_miou``, ``epochs_trained``,
``train_seconds``, ``validation``) is written here, the same for every stage; ``train_seconds`` is
the sum over the history's epochs, so a resumed training counts every epoch it ran, not only
those of the last process.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import torch
from torch import nn
from torch.utils.data import Dataset

from pcss.io.atomic import atomic_path
from pcss.train.config import TrainConfig
from pcss.train.loop import History, fit
from pcss.train.model_files import (ModelFileError, brief, load_weights, read_sidecar, read_state, save_weights,
                                    weights_header)
from pcss.train.sidecars import Build, Check, check_sidecar, check_weights_fit


def count_parameters(model: nn.Module) -> int:
    """The number of trainable parameters (works on the meta device, without allocating weights)."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def history_path(model_path: str | Path) -> Path:
    """MODEL.safetensors -> MODEL.history.json."""
    return Path(str(model_path).removesuffix(".safetensors") + ".history.json")


def training_config(training: Mapping[str, Any], threads: int | None = None) -> TrainConfig:
    """A stage's training settings with the job's thread count (the workflow's, not the config's)."""
    return TrainConfig.from_dict({**training, **({"threads": threads} if threads else {})})


def train_model(build: Build, architecture: Mapping[str, Any], train_data: Dataset, val_data: Dataset | None, *,
                loss, config: TrainConfig, seed: int, n_classes: int, checkpoints: str | Path,
                model_path: str | Path, sidecar: Mapping[str, Any], validation: Mapping[str, Any],
                describe: str = "", progress: bool = True, collate_fn=None) -> dict[str, Any]:
    """Train ``build(architecture)`` and publish its best epoch; returns the sidecar written.

    ``validation`` says what chose the best epoch (which frames, which region, or none), so that
    a reader of the model knows what its validation score means."""
    torch.manual_seed(seed)
    model = build(architecture)
    history = fit(model, train_data, val_data, loss=loss, config=config, workdir=checkpoints,
                  n_classes=n_classes, progress=progress, describe=describe, collate_fn=collate_fn)
    state, _ = load_weights(history.best_weights)
    written = {**sidecar, "architecture": dict(architecture), "training": config.to_dict(),
               "parameters": count_parameters(model), **training_record(history), "validation": dict(validation)}
    save_weights(model_path, state, written)
    with atomic_path(history_path(model_path)) as tmp:
        tmp.write_bytes((Path(checkpoints) / "history.json").read_bytes())
    return written


def training_record(history: History) -> dict[str, Any]:
    """What the sidecar says of a training: its best epoch and the time every epoch took."""
    return {"best_epoch": history.best_epoch, "best_val_miou": history.best_val_miou,
            "epochs_trained": len(history.epochs), "train_seconds": history.train_seconds}


def load_model(path: str | Path, kind: str, build: Build, device: str | torch.device = "cpu", *,
               schema: str, check: Check | None = None):
    """(network in eval mode, sidecar) of a model file whose sidecar's kind is ``kind``.

    The sidecar must fit the built-in schema ``schema`` (with every torch model's keys) and
    ``check``, and the weights' shapes (from the file's header) the network its architecture
    describes; ModelFileError naming the file and the key otherwise."""
    path = Path(path)
    shapes = weights_header(path)
    sidecar = read_sidecar(path)
    if sidecar.get("kind") != kind:
        raise ModelFileError(f"{path}: not a {kind} model (kind {brief(sidecar.get('kind'))})")
    check_sidecar(path, sidecar, schema, check)
    check_weights_fit(path, build, sidecar["architecture"], shapes)
    state = read_state(path, sidecar, device)
    model = build(sidecar["architecture"])
    model.load_state_dict(state)
    return model.eval(), sidecar
