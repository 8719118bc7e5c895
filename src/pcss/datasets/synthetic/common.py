"""Helpers shared by the three generators: config checks, placement transforms, writing."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pyarrow as pa

from pcss.errors import ConfigError


def check_config(cfg: Any, positive: Sequence[str] = (), non_negative: Sequence[str] = (),
                 ranges: Sequence[str] = (), triples: Sequence[str] = ()) -> None:
    """Coerce list-valued fields (from YAML) to tuples and check values; ConfigError names the key."""
    name = type(cfg).__name__
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if isinstance(value, list):
            object.__setattr__(cfg, f.name, tuple(value))
    for key in positive:
        value = getattr(cfg, key)
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not value > 0:
            raise ConfigError(f"{name}.{key} must be a positive number, got {value!r}")
    for key in non_negative:
        value = getattr(cfg, key)
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not value >= 0:
            raise ConfigError(f"{name}.{key} must be a number >= 0, got {value!r}")
    for key in ranges:
        value = getattr(cfg, key)
        if (not isinstance(value, tuple) or len(value) != 2
                or not all(isinstance(v, (int, float)) for v in value) or not 0 < value[0] <= value[1]):
            raise ConfigError(f"{name}.{key} must be a range [low, high] with 0 < low <= high, got {value!r}")
    for key in triples:
        value = getattr(cfg, key)
        if not isinstance(value, tuple) or len(value) != 3 or not all(isinstance(v, (int, float)) for v in value):
            raise ConfigError(f"{name}.{key} must be three numbers, got {value!r}")


def place(vertices: np.ndarray, yaw: float = 0.0, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Rotate local vertices about z by `yaw` (rad), then translate by `offset`."""
    v = np.asarray(vertices, float)
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.empty_like(v)
    out[:, 0] = c * v[:, 0] - s * v[:, 1] + offset[0]
    out[:, 1] = s * v[:, 0] + c * v[:, 1] + offset[1]
    out[:, 2] = v[:, 2] + offset[2]
    return out


def write_table(table: pa.Table, path: Path, **opts: Any) -> Path:
    """Write through pcss.io (atomic, format from the extension) and return the path."""
    from pcss import io

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    io.write(table, path, **opts)
    return path


def class_names(classes: dict[int, str]) -> dict[str, str]:
    return {str(k): v for k, v in sorted(classes.items())}
