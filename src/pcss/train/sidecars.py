"""A torch model's sidecar and weights checked before anything is built from them.

A sidecar is input: a file can be edited or crafted, and what it says decides how much memory
and time loading and prediction take (points per sample, image size, channels, classes). So
``pcss.train.publish.load_model`` refuses a model, with a ModelFileError naming the file and
the key, unless

1. the sidecar fits its kind's schema (``sidecar_schema``: ``torch_model.schema.yaml``, the keys
   every torch model has, merged with the kind's own, e.g. ``point_model.schema.yaml``): known
   keys only, each typed and bounded;
2. the kind's own check passes (``check``: keys that must agree with each other, which a schema
   cannot say; it raises ValueError naming them, ``check_neighbourhood`` helps);
3. the network the architecture record describes, built on the meta device (no memory), has
   exactly the tensors of the safetensors header, shape for shape (``check_weights_fit``).

Only then are the weights read and the network built.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any, Callable, Mapping

import torch
from torch import nn

from pcss.errors import ConfigError
from pcss.schema import load_schema, validate_against
from pcss.train.model_files import ModelFileError, brief, sidecar_path

Build = Callable[[Mapping[str, Any]], nn.Module]
Check = Callable[[Mapping[str, Any]], None]

# A model's neighbourhood is computed on every cloud it labels: these bound its cost.
MAX_NEIGHBOURS = 10_000
MAX_DISTANCE = 20.0     # metres
MAX_RADII = 16
_LISTED = 3             # tensors named per kind of misfit


@functools.cache
def sidecar_schema(name: str) -> dict:
    """The built-in schema ``name`` (a kind's sidecar keys) with ``torch_model``'s (every kind's):
    properties, required keys, conditions (``allOf``: the training record a trained model has,
    an imported one lacks) and ``$defs`` of both."""
    base, own = load_schema("torch_model"), load_schema(name)
    return {**base, **own, "properties": {**base["properties"], **own.get("properties", {})},
            "required": [*base["required"], *own.get("required", [])],
            "allOf": [*base.get("allOf", []), *own.get("allOf", [])],
            "$defs": {**base.get("$defs", {}), **own.get("$defs", {})}}


def check_sidecar(path: str | Path, sidecar: Mapping[str, Any], schema: str, check: Check | None = None) -> None:
    """ModelFileError naming the sidecar and the key unless ``sidecar`` fits the schema and ``check``."""
    side = sidecar_path(path)
    try:
        validate_against(sidecar_schema(schema), sidecar, f"{side} (the sidecar of {Path(path).name})", strict=True)
    except ConfigError as exc:
        raise ModelFileError(str(exc)) from None
    if check is None:
        return
    try:
        check(sidecar)
    except ValueError as exc:
        raise ModelFileError(f"{side}: {exc}") from None


def check_weights_fit(path: str | Path, build: Build, architecture: Mapping[str, Any],
                      shapes: Mapping[str, tuple[int, ...]]) -> None:
    """ModelFileError unless ``build(architecture)`` has exactly the tensors ``shapes`` (the
    safetensors header's) of the same shapes; the network is built on the meta device."""
    side = sidecar_path(path)
    try:
        with torch.device("meta"):
            expected = {name: tuple(t.shape) for name, t in build(architecture).state_dict().items()}
    except (ValueError, TypeError, RuntimeError) as exc:
        raise ModelFileError(f"{side}: its architecture {dict(architecture)} cannot be built ({exc})") from None
    misfits = _misfits(expected, shapes)
    if misfits:
        raise ModelFileError(f"{path}: the weights do not fit the architecture its sidecar {side.name} "
                             f"describes ({dict(architecture)}): {'; '.join(misfits)}")


def _misfits(expected: Mapping[str, tuple], found: Mapping[str, tuple]) -> list[str]:
    """What differs between the network's tensors and the file's, a few names of each kind."""
    missing = [n for n in expected if n not in found]
    extra = [n for n in found if n not in expected]
    other = [f"{n} {list(found[n])} (the network's {list(expected[n])})"
             for n in expected if n in found and tuple(found[n]) != expected[n]]
    out = []
    for what, names in (("missing from the file", missing), ("not in the network", extra),
                        ("of another shape", other)):
        if names:
            more = f" and {len(names) - _LISTED} more" if len(names) > _LISTED else ""
            out.append(f"{len(names)} tensor(s) {what}: {', '.join(names[:_LISTED])}{more}")
    return out


def check_neighbourhood(spec: str, key: str) -> None:
    """ValueError naming ``key`` unless ``spec`` is a neighbourhood within the bounds above."""
    from pcss.features.neighbourhoods import Neighbourhood

    try:
        parsed = Neighbourhood.parse(spec)
    except ValueError as exc:
        raise ValueError(f"{key}: {exc}") from None
    if (parsed.count or 0) > MAX_NEIGHBOURS or parsed.distance > MAX_DISTANCE or len(parsed.radii) > MAX_RADII:
        raise ValueError(f"{key}: neighbourhood {spec!r} is beyond what a model may ask (at most "
                         f"{MAX_NEIGHBOURS} neighbours, {MAX_RADII} radii, {MAX_DISTANCE:g} m)")


def agree(key: str, value: Any, other_key: str, other: Any) -> None:
    """ValueError naming both keys unless ``value == other``."""
    if value != other:
        raise ValueError(f"{key} {brief(value)} does not agree with {other_key} {brief(other)}")
