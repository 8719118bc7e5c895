"""An Open3D-ML RandLA-Net checkpoint as a pcss model file (``pcss import-model open3d-ml``).

``import_open3d_ml(CHECKPOINT, CONFIG, OUT)``:

1. the config as pcss settings (``pcss.points.open3d_ml.describe``: refused, naming the key,
   where pcss cannot represent its inputs or preprocessing), checked as ``pcss predict`` will
   check the sidecar (the ``point_model`` schema's bounds and ``check_point_sidecar``);
2. the checkpoint, read with ``torch.load(weights_only=True)`` only: tensors, numbers, strings
   and the containers of them load, any other pickled object (a class, a function: what a full
   unpickler would call) stops the read, and the checkpoint is refused naming the object;
   nothing in it runs. Open3D-ML's ``save_ckpt`` writes ``epoch``, ``model_state_dict``,
   ``optimizer_state_dict`` (Adam's tensors and numbers) and ``scheduler_state_dict``
   (ExponentialLR's numbers): all of it loads so; only ``model_state_dict`` is used (a bare
   state dict is taken too);
3. the weights into pcss's RandLA-Net (``pcss.points.randlanet.from_open3d_ml``, one for one),
   which must fit the config's network;
4. the sidecar completed (parameters, the checkpoint's SHA-256 and epoch) and checked again,
   then weights and sidecar written (``save_weights``: atomic, the weights first). Nothing is
   written before every check has passed, and neither file may be the checkpoint or the config.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import torch

from pcss.datasets.download import sha256_file
from pcss.errors import ConfigError
from pcss.io.atomic import refuse_overwriting
from pcss.io.inputs import input_file
from pcss.points.jobs import SIDECAR_SCHEMA, build_point_network, check_point_sidecar
from pcss.points.open3d_ml import describe, read_config
from pcss.points.randlanet import from_open3d_ml
from pcss.schema import validate_against
from pcss.train.model_files import SUFFIX, save_weights, sidecar_document, sidecar_path
from pcss.train.publish import count_parameters
from pcss.train.sidecars import sidecar_schema

# A RandLA-Net checkpoint with Adam's state is tens of MB (Toronto-3D's: 60 MB); torch.load
# holds the whole file in memory.
MAX_CHECKPOINT = 2 * 2**30
# Where a sidecar key comes from in the config (named when the schema refuses a value).
CONFIG_KEYS = {"sampling/num_points": "model.num_points", "sampling/k": "model.num_neighbors",
               "sampling/grid": "model.grid_size", "sampling/ratios": "model.sub_sampling_ratio",
               "architecture/dims": "model.dim_output", "architecture/feature_dim": "model.dim_features",
               "architecture/n_classes": "model.num_classes", "architecture/in_channels": "model.in_channels"}


def import_open3d_ml(checkpoint: str | Path, config: str, output: str | Path) -> dict[str, Any]:
    """Write ``output`` (``.safetensors``) and its sidecar from an Open3D-ML checkpoint and
    config (module docstring); returns the sidecar written."""
    output = Path(output)
    if output.suffix != SUFFIX:
        raise ConfigError(f"{output}: a pcss model file ends in {SUFFIX} (its sidecar .json is written beside it)")
    checkpoint = input_file(checkpoint, cloud=False)
    cfg = read_config(config)
    refuse_overwriting([output, sidecar_path(output)], [checkpoint, cfg.path])
    sidecar = describe(cfg.doc, cfg.label)
    sidecar["imported"].update({"config": cfg.label, "config_sha256": cfg.sha256, "version": cfg.version,
                                "checkpoint": checkpoint.name})
    # the config's settings checked (bounds, agreement) before the checkpoint is opened
    check_imported_sidecar({**sidecar, "parameters": 0, "imported": {**sidecar["imported"],
                                                                     "checkpoint_sha256": "0" * 64}}, cfg.label)
    state, epoch = read_checkpoint(checkpoint)
    model = fit_weights(state, sidecar["architecture"], checkpoint, cfg.label)
    sidecar["parameters"] = count_parameters(model)
    sidecar["imported"].update({"checkpoint_sha256": sha256_file(checkpoint), "epoch": epoch})
    check_imported_sidecar(sidecar, cfg.label)
    save_weights(output, model.state_dict(), sidecar)
    return sidecar


def read_checkpoint(path: Path) -> tuple[dict[str, torch.Tensor], int | None]:
    """(the state dict, the epoch or None) of an Open3D-ML checkpoint, read with
    ``weights_only=True``; ConfigError naming the file and why otherwise."""
    size = path.stat().st_size
    if size > MAX_CHECKPOINT:
        raise ConfigError(f"{path}: {size / 2**30:.1f} GiB, more than the {MAX_CHECKPOINT / 2**30:.0f} GiB a "
                          "RandLA-Net checkpoint needs; not read")
    try:
        loaded = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:      # input: a crafted file may raise anything while it is parsed
        raise ConfigError(f"{path}: {_unreadable(exc)}") from None
    state = loaded.get("model_state_dict") if isinstance(loaded, dict) and "model_state_dict" in loaded \
        else loaded
    if not (isinstance(state, dict) and state
            and all(isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items())):
        found = sorted(map(str, loaded))[:8] if isinstance(loaded, dict) else type(loaded).__name__
        raise ConfigError(f"{path}: not an Open3D-ML checkpoint: no model_state_dict of named tensors "
                          f"(it holds {found})")
    epoch = loaded.get("epoch") if isinstance(loaded, dict) else None
    ok = isinstance(epoch, int) and not isinstance(epoch, bool) and epoch >= 0
    return state, epoch if ok else None


def _unreadable(exc: Exception) -> str:
    """Why torch.load(weights_only=True) stopped, in a line."""
    text = str(exc)
    found = re.search(r"GLOBAL ([\w.]+)", text)
    if found:
        return (f"refused: it holds a pickled object ({found.group(1)}) beyond tensors and numbers; pcss "
                "reads checkpoints with torch.load(weights_only=True), which loads no such object and runs "
                "nothing, so the file was not read further")
    if "Weights only load failed" in text:
        why = re.search(r"WeightsUnpickler error:\s*(.+?)(?:\n\s*\n|$)", text, re.S)
        return (f"not a checkpoint that torch.load(weights_only=True) reads "
                f"({' '.join(why.group(1).split())[:200] if why else 'not a plain pickle of tensors'})")
    return f"not a readable torch checkpoint ({type(exc).__name__}: {text.splitlines()[0][:200] if text else ''})"


def fit_weights(state: dict[str, torch.Tensor], architecture: dict[str, Any], checkpoint: Path,
                where: str) -> torch.nn.Module:
    """pcss's RandLA-Net of ``architecture`` holding the checkpoint's weights."""
    fc0 = state.get("fc0.weight")
    channels = architecture["in_channels"]
    if fc0 is not None and fc0.dim() == 2 and fc0.shape[1] != channels:
        raise ConfigError(f"{checkpoint}: its network takes {fc0.shape[1]} input channels (fc0.weight), {where} "
                          f"feeds {channels} (model.in_channels): not a checkpoint of this config")
    model = build_point_network(architecture)
    try:
        model.load_state_dict(from_open3d_ml(state, model))
    except (ValueError, RuntimeError) as exc:
        raise ConfigError(f"{checkpoint}: its weights do not fit the RandLA-Net {where} describes ({exc})") from None
    return model.eval()


def check_imported_sidecar(sidecar: dict[str, Any], where: str) -> None:
    """ConfigError naming the config (and its key) unless ``sidecar`` is one ``pcss predict``
    loads: the point_model schema (with the format keys save_weights adds) and its checks."""
    document = sidecar_document(sidecar, "0" * 64)
    try:
        validate_against(sidecar_schema(SIDECAR_SCHEMA), document, f"{where}, as a pcss model,", strict=True)
        check_point_sidecar(document)
    except ConfigError as exc:
        message = str(exc)
    except ValueError as exc:
        message = f"{where}, as a pcss model: {exc}"
    else:
        return
    keys = [f"{k} is {v}" for k, v in CONFIG_KEYS.items() if k in message]
    raise ConfigError(message if not keys else f"{message}\n  ({'; '.join(keys)} in the config)")
