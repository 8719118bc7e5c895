"""Torch model files that execute nothing when loaded: safetensors weights plus a JSON sidecar.

The format (``pcss-torch-model``, format version 1)
----------------------------------------------------

``NAME.safetensors``  the state dict (tensors only: safetensors has no code, no pickle);
``NAME.json``         the sidecar: what using the weights needs, given by the writer (architecture,
                      bands, normalisation, projection, class names, ...: keys pcss.train does not
                      interpret), plus ``format``, ``format_version``, ``pcss_version``,
                      ``torch_version`` and ``weights_sha256`` (the SHA-256 of the weights file,
                      so that a sidecar is never paired with other weights).

Both are written atomically (temp file, then rename), the weights first. Loading reads the
sidecar as JSON and the weights through safetensors only, after checking the file's first bytes
are a safetensors header: a pickle or a ``torch.save`` archive renamed ``.safetensors`` is refused
from its header, never unpickled.
"""

from __future__ import annotations

import hashlib
import json
import struct
from pathlib import Path
from typing import Any, Mapping

import torch

from pcss.io.atomic import atomic_path, json_safe, write_json

FORMAT = "pcss-torch-model"
FORMAT_VERSION = 1
SUFFIX = ".safetensors"
RESERVED = ("format", "format_version", "pcss_version", "torch_version", "weights_sha256")
_MAX_HEADER = 100 * 2**20


class ModelFileError(ValueError):
    """A torch model file (weights or sidecar) is unusable; the message names the file."""


def sidecar_path(path: str | Path) -> Path:
    """The sidecar beside a weights file: model.safetensors -> model.json."""
    return Path(path).with_suffix(".json")


def save_weights(path: str | Path, state_dict: Mapping[str, torch.Tensor], sidecar: Mapping[str, Any]) -> Path:
    """Write ``state_dict`` to ``path`` (``*.safetensors``) and ``sidecar`` (plus the format keys) beside it."""
    from safetensors.torch import save_file

    import pcss

    path = Path(path)
    if path.suffix != SUFFIX:
        raise ValueError(f"{path}: a pcss torch model file ends in {SUFFIX}")
    taken = sorted(set(RESERVED) & set(sidecar))
    if taken:
        raise ValueError(f"{path}: sidecar keys {taken} are written by save_weights itself")
    tensors = {}
    for name, tensor in state_dict.items():
        if not isinstance(tensor, torch.Tensor):
            raise TypeError(f"{path}: state dict entry {name!r} is a {type(tensor).__name__}, not a tensor")
        # An independent contiguous CPU copy: safetensors refuses tensors that share memory (tied weights).
        tensors[str(name)] = tensor.detach().to("cpu", copy=True).contiguous()
    with atomic_path(path) as tmp:
        save_file(tensors, str(tmp))
        digest = _sha256(tmp)
    document = {**json_safe(dict(sidecar)), "format": FORMAT, "format_version": FORMAT_VERSION,
                "pcss_version": pcss.__version__, "torch_version": torch.__version__,
                "weights_sha256": digest}
    write_json(sidecar_path(path), document)
    return path


def load_weights(path: str | Path, device: str | torch.device = "cpu") -> tuple[dict[str, torch.Tensor], dict]:
    """The state dict (on ``device``) and the sidecar of a file written by ``save_weights``.

    ModelFileError naming the file when either is missing, not of this format, damaged, or when
    the sidecar belongs to other weights.
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: no such model file")
    _check_header(path)
    side = read_sidecar(path)
    if _sha256(path) != side.get("weights_sha256"):
        raise ModelFileError(f"{path}: the weights are not the ones its sidecar {sidecar_path(path).name} "
                             "was written for (SHA-256 differs); write the model again")
    try:
        state = load_file(str(path), device=str(device))
    except (SafetensorError, OSError, ValueError, RuntimeError) as exc:
        raise ModelFileError(f"{path}: not a readable safetensors file ({exc})") from None
    return state, side


def read_sidecar(path: str | Path) -> dict[str, Any]:
    """The sidecar of weights file ``path``, checked (the weights are not read)."""
    path = Path(path)
    side = sidecar_path(path)
    if not side.is_file():
        raise ModelFileError(f"{side}: the sidecar of {path.name} is missing (a model is the "
                             f"{SUFFIX} file and its .json together)")
    try:
        doc = json.loads(side.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"{side}: not a readable model sidecar (not JSON: {exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise ModelFileError(f"{side}: not a pcss torch model sidecar (format {found!r})")
    version = doc.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ModelFileError(f"{side}: not a readable model sidecar (format version {version!r})")
    if version > FORMAT_VERSION:
        raise ModelFileError(f"{side}: model format version {version} is newer than this pcss "
                             f"reads ({FORMAT_VERSION}); update pcss")
    return doc


def _check_header(path: Path) -> None:
    """A safetensors file: 8 bytes little-endian header length, then that much JSON (an object)."""
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(8)
        if len(head) < 8:
            raise ModelFileError(f"{path}: not a safetensors file ({size} bytes)")
        (length,) = struct.unpack("<Q", head)
        if not 2 <= length <= min(_MAX_HEADER, size - 8):
            raise ModelFileError(f"{path}: not a safetensors file ({_what(head)})")
        header = fh.read(length)
    try:
        ok = isinstance(json.loads(header.decode("utf-8")), dict)
    except (UnicodeDecodeError, json.JSONDecodeError):
        ok = False
    if not ok:
        raise ModelFileError(f"{path}: not a safetensors file (its header is not a JSON object: {_what(head)})")


def _what(head: bytes) -> str:
    if head[:1] == b"\x80":
        return "it looks like a pickle; pcss never unpickles a model file"
    if head[:4] == b"PK\x03\x04":
        return "it looks like a torch.save zip archive; pcss loads safetensors only"
    return f"it starts with {head!r}"


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(2**20), b""):
            digest.update(block)
    return digest.hexdigest()
