"""Atomic file writes: a temp file beside the target, renamed into place only on success.

A failed or interrupted write therefore never leaves a file that a later step would take as
complete, and never clobbers a good file that was already there.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator, Mapping


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto `target` on success.

    The temp name keeps the target's suffix, so libraries that choose a format (or LAZ
    compression) from the extension behave as they would on the real name.
    """
    target = Path(target)
    if target.is_dir():
        raise IsADirectoryError(errno.EISDIR, "the output is a folder, not a file", str(target))
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=".tmp" + target.suffix,
                               dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp creates 0600; give the result the permissions a plain open() would.
        if tmp_path.is_file():
            os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def json_safe(value: Any) -> Any:
    """JSON-safe copy: numpy to Python, NaN/inf to None, tuples to lists, paths to strings."""
    import numpy as np

    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path: str | Path, document: Any, indent: int = 2) -> Path:
    """Write ``document`` as JSON atomically (``json_safe`` first, so NaN is ``null``)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(json_safe(document), indent=indent, allow_nan=False) + "\n")
    return path


def refuse_overwriting_inputs(output: str | Path, *inputs: str | Path | None) -> None:
    """ConfigError when ``output`` would replace one of ``inputs``: the same path once links are
    resolved, or the same file under another name (a hard link). Call it before any work, so
    that a command refused leaves everything as it was."""
    from pcss.errors import ConfigError

    out = Path(output)
    for given in inputs:
        if given is None:
            continue
        source = Path(given)
        same = out.resolve() == source.resolve()
        if not same and out.exists() and source.exists():
            same = os.path.samefile(out, source)
        if same:
            raise ConfigError(f"{output}: the output is the input {given}; write to another file")
