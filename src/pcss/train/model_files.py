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

Both files are input (a model can be edited or crafted): the header and the sidecar are bounded
in size and nesting before they are parsed (``pcss.schema.parse_json``), and ``weights_header``
gives each tensor's shape from the header alone, so that a caller can check the weights against
what a sidecar describes before reading them (``pcss.train.publish.load_model``).
"""

from __future__ import annotations

import hashlib
import struct
import zipfile
from pathlib import Path
from typing import Any, Mapping

import torch

from pcss.errors import ConfigError
from pcss.io.atomic import atomic_path, json_safe, write_json
from pcss.schema import JSON_MAX_BYTES, parse_json

FORMAT = "pcss-torch-model"
FORMAT_VERSION = 1
SUFFIX = ".safetensors"
RESERVED = ("format", "format_version", "pcss_version", "torch_version", "weights_sha256")
# A safetensors header is a flat table of tensors (name -> dtype, shape, offsets): a few hundred
# bytes per tensor, three levels deep.
_MAX_HEADER = 16 * 2**20
_HEADER_DEPTH = 3
_MAX_DIMS = 8


class ModelFileError(ConfigError):
    """A torch model file (weights or sidecar) is unusable; the message names the file (and the
    key). A ConfigError: input the user gave, reported as ``pcss: error: ...`` (exit 2)."""


def brief(value: Any, limit: int = 120) -> str:
    """``repr(value)``, clipped: a value from a crafted file can be megabytes long."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def sidecar_path(path: str | Path) -> Path:
    """The sidecar beside a weights file: model.safetensors -> model.json."""
    return Path(path).with_suffix(".json")


def save_weights(path: str | Path, state_dict: Mapping[str, torch.Tensor], sidecar: Mapping[str, Any]) -> Path:
    """Write ``state_dict`` to ``path`` (``*.safetensors``) and ``sidecar`` (plus the format keys) beside it."""
    from safetensors.torch import save_file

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
    write_json(sidecar_path(path), sidecar_document(sidecar, digest))
    return path


def sidecar_document(sidecar: Mapping[str, Any], weights_sha256: str) -> dict[str, Any]:
    """The sidecar as ``save_weights`` writes it: ``sidecar`` plus the format keys (``RESERVED``)."""
    import pcss

    return {**json_safe(dict(sidecar)), "format": FORMAT, "format_version": FORMAT_VERSION,
            "pcss_version": pcss.__version__, "torch_version": torch.__version__,
            "weights_sha256": weights_sha256}


def load_weights(path: str | Path, device: str | torch.device = "cpu") -> tuple[dict[str, torch.Tensor], dict]:
    """The state dict (on ``device``) and the sidecar of a file written by ``save_weights``.

    ModelFileError naming the file when either is missing, not of this format, damaged, or when
    the sidecar belongs to other weights.
    """
    weights_header(path)
    side = read_sidecar(path)
    return read_state(path, side, device), side


def read_state(path: str | Path, sidecar: Mapping[str, Any], device: str | torch.device = "cpu") -> dict[str, torch.Tensor]:
    """The tensors of weights file ``path``, once they are the ones ``sidecar`` was written for."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = Path(path)
    if _sha256(path) != sidecar.get("weights_sha256"):
        raise ModelFileError(f"{path}: the weights are not the ones its sidecar {sidecar_path(path).name} "
                             "was written for (SHA-256 differs); write the model again")
    try:
        return load_file(str(path), device=str(device))
    except (SafetensorError, OSError, ValueError, RuntimeError) as exc:
        raise ModelFileError(f"{path}: not a readable safetensors file ({exc})") from None


def read_sidecar(path: str | Path) -> dict[str, Any]:
    """The sidecar of weights file ``path``, checked (the weights are not read)."""
    path = Path(path)
    side = sidecar_path(path)
    if not side.is_file():
        raise ModelFileError(f"{side}: the sidecar of {path.name} is missing (a model is the "
                             f"{SUFFIX} file and its .json together)")
    with open(side, "rb") as fh:   # one byte past the bound is enough for parse_json to refuse it
        raw = fh.read(JSON_MAX_BYTES + 1)
    doc = parse_json(raw, f"{side}: not a readable model sidecar", error=ModelFileError)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise ModelFileError(f"{side}: not a pcss torch model sidecar (format {brief(found)})")
    version = doc.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ModelFileError(f"{side}: not a readable model sidecar (format_version {brief(version)})")
    if version > FORMAT_VERSION:
        raise ModelFileError(f"{side}: model format_version {version} is newer than this pcss "
                             f"reads ({FORMAT_VERSION}); update pcss")
    return doc


def weights_header(path: str | Path) -> dict[str, tuple[int, ...]]:
    """Each tensor's shape, read from the safetensors header only: 8 bytes little-endian header
    length, then that much JSON, an object of ``name: {dtype, shape, data_offsets}`` (and
    ``__metadata__``). ModelFileError naming the file for anything else."""
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: no such model file")
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(8)
        if len(head) < 8:
            raise ModelFileError(f"{path}: not a safetensors file ({size} bytes)")
        (length,) = struct.unpack("<Q", head)
        if not 2 <= length <= min(_MAX_HEADER, size - 8):
            raise ModelFileError(f"{path}: not a safetensors file ({_what(path, head)})")
        header = fh.read(length)
    doc = parse_json(header, f"{path}: not a safetensors file, its header", max_depth=_HEADER_DEPTH,
                     error=ModelFileError)
    if not isinstance(doc, dict):
        raise ModelFileError(f"{path}: not a safetensors file (its header is not a JSON object: {_what(path, head)})")
    return {name: _shape(path, name, entry) for name, entry in doc.items() if name != "__metadata__"}


def _shape(path: Path, name: str, entry: Any) -> tuple[int, ...]:
    shape = entry.get("shape") if isinstance(entry, dict) else None
    if not (isinstance(shape, list) and len(shape) <= _MAX_DIMS
            and all(isinstance(d, int) and not isinstance(d, bool) and d >= 0 for d in shape)):
        raise ModelFileError(f"{path}: not a safetensors file (tensor {name[:80]!r} has no shape of at most "
                             f"{_MAX_DIMS} sizes in its header)")
    return tuple(shape)


def _what(path: Path, head: bytes) -> str:
    if head[:1] == b"\x80":
        return "it looks like a pickle; pcss never unpickles a model file"
    if head[:4] == b"PK\x03\x04" and _is_classic(path):
        return ("it is a pcss classic model (a .pcssmodel archive of a scikit-learn pipeline), not a "
                "torch model: label a cloud with it with `pcss predict`")
    if head[:4] == b"PK\x03\x04":
        return "it looks like a torch.save zip archive; pcss loads safetensors only"
    return f"it starts with {head!r}"


def _is_classic(path: Path) -> bool:
    """A zip archive holding a classic model's header.json (pcss.classic.model_io; listed, not read)."""
    try:
        with zipfile.ZipFile(path) as zf:
            return "header.json" in zf.namelist()
    except (zipfile.BadZipFile, OSError, ValueError):
        return False


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(2**20), b""):
            digest.update(block)
    return digest.hexdigest()
