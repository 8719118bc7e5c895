"""The checkpoint a training writes after every epoch (``last.pt``), and what makes one resumable.

A checkpoint holds tensors, dicts, lists and primitives only: it is written with ``torch.save``
(atomically: temp file, then rename) and read with ``torch.load(..., weights_only=True)``, which
builds no object of the file's choosing. Its ``fingerprint`` says what was trained (the settings
that change the computation, the model's class and parameter shapes, the loss, the classes, the
number of training and validation items);
a checkpoint is resumed only under the same fingerprint.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Callable, Mapping

import torch

from pcss.errors import ConfigError
from pcss.io.atomic import atomic_path, json_safe
from pcss.train.config import TrainConfig
from pcss.train.model_files import ModelFileError

FORMAT = "pcss-train-checkpoint"
FORMAT_VERSION = 1


def qualified_name(obj: Any) -> str:
    """module.QualName of a function, or of an object's class."""
    kind = obj if callable(obj) and hasattr(obj, "__qualname__") else type(obj)
    return f"{kind.__module__}.{kind.__qualname__}"


def _tensor_digest(state: dict[str, torch.Tensor], values: bool) -> str:
    digest = hashlib.sha256()
    for name, tensor in sorted(state.items()):
        digest.update(f"{name}:{tuple(tensor.shape)}:{tensor.dtype};".encode())
        if values:
            digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return digest.hexdigest()[:16]


def fingerprint(config: TrainConfig, model: torch.nn.Module, loss: Callable, n_classes: int,
                ignore_index: int, items: Mapping[str, int] | None = None) -> dict[str, Any]:
    """What a checkpoint must match to be resumed (JSON-safe); ``items``: the number of items of
    each part of the data (other data of another size cannot resume the same order)."""
    loss_part: dict[str, Any] = {"name": qualified_name(loss)}
    if isinstance(loss, torch.nn.Module):      # e.g. the class weights of WeightedCrossEntropy
        loss_part["state"] = _tensor_digest(loss.state_dict(), values=True)
    return json_safe({
        "config": config.fingerprint(),
        "model": qualified_name(model),
        "parameters": _tensor_digest(model.state_dict(), values=False),
        "loss": loss_part,
        "n_classes": int(n_classes),
        "ignore_index": int(ignore_index),
        "items": dict(items or {}),
    })


def differences(old: dict[str, Any], new: dict[str, Any], prefix: str = "") -> list[str]:
    """'key: old -> new' for every leaf that differs."""
    out = []
    for key in sorted(set(old) | set(new), key=str):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += differences(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key}: {a!r} -> {b!r}")
    return out


def save_checkpoint(path: str | Path, *, epoch: int, model: torch.nn.Module, optimizer, scheduler,
                    scaler, history: list[dict], best_epoch: int | None, best_val_miou: float | None,
                    fingerprint: dict[str, Any]) -> Path:
    payload = {
        "format": FORMAT, "format_version": FORMAT_VERSION,
        "epoch": int(epoch),
        "model": model.state_dict(),
        "optimizer": optimizer.state_dict(),
        "scheduler": scheduler.state_dict(),
        "scaler": scaler.state_dict(),
        "history": json_safe(history),
        "best_epoch": best_epoch,
        "best_val_miou": best_val_miou,
        "fingerprint": json.dumps(fingerprint, sort_keys=True),
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    return Path(path)


def load_checkpoint(path: str | Path, expected: dict[str, Any]) -> dict[str, Any]:
    """The checkpoint at ``path``, its fingerprint checked against ``expected``.

    ModelFileError when the file is not a readable checkpoint, ConfigError (naming the file, what
    differs, and what to do) when it was written for another training.
    """
    path = Path(path)
    restart = f"delete the folder {path.parent} to train from scratch, or train into another folder"
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any failure to read is the same refusal
        raise ModelFileError(f"{path}: not a readable training checkpoint ({type(exc).__name__}: "
                             f"{exc}); {restart}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ModelFileError(f"{path}: not a pcss training checkpoint; {restart}")
    if payload.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(f"{path}: checkpoint format version {payload.get('format_version')!r}, "
                             f"this pcss resumes {FORMAT_VERSION}; {restart}")
    found = json.loads(payload["fingerprint"])
    if found != expected:
        changed = "; ".join(differences(found, expected))
        raise ConfigError(f"{path}: this checkpoint was written by another training ({changed}); {restart}")
    return payload
