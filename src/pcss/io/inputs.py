"""What a command is given, checked before it is used: input files, column names, list options.

Every check names the file or the option: a file with ``CloudFormatError`` (``pcss: error: FILE:
...``), an option with ``ConfigError`` (``pcss: error: --OPTION: ...``). Nothing here imports an
array library: the command line's parsers use it.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Sequence

from pcss.errors import CloudFormatError, ConfigError

MAX_COLUMN_NAME = 255   # characters (pcss.io.own_metadata.MAX_NAME)

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a device"),
          (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"))


def file_problem(path: str | Path) -> str | None:
    """Why ``path`` cannot be read as an input file (None: a regular file, links followed).

    Asked before anything opens it: open() of a named pipe waits for a writer forever, a device
    reads without end, and a folder fails inside each library with its own message."""
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return "file does not exist"
    except (OSError, ValueError) as exc:   # a loop of links, a name too long, a NUL byte
        return f"cannot be read ({getattr(exc, 'strerror', None) or exc})"
    if stat.S_ISREG(mode):
        return None
    kind = next((name for test, name in _KINDS if test(mode)), "not a file")
    return f"is {kind}, not a regular file"


def input_file(path: str | Path, cloud: bool = True) -> Path:
    """``path``, a regular file to read; an error naming it otherwise: CloudFormatError for a
    cloud, ConfigError for another input (``cloud=False``: a model, a sidecar, a config)."""
    problem = file_problem(path)
    if problem is not None:
        raise CloudFormatError(path, problem) if cloud else ConfigError(f"{path}: {problem}")
    return Path(path)


def optional_input_file(path: str | Path, cloud: bool = True) -> bool:
    """Whether ``path`` (a file read when present: a sidecar, a label file) is there to read;
    ``input_file``'s error when something that is not a regular file stands under its name."""
    if not os.path.lexists(path):
        return False
    input_file(path, cloud)
    return True


def column_name(option: str, name: str) -> str:
    """``name`` given for a column by ``option``: 1 to 255 characters, not only blanks."""
    if not isinstance(name, str) or not name.strip() or len(name) > MAX_COLUMN_NAME:
        raise ConfigError(f"{option}: a column name of 1 to {MAX_COLUMN_NAME} characters, got {str(name)[:60]!r}")
    return name


def unique(option: str, items: Sequence[str]) -> list[str]:
    """``items`` of a list option, each once: a repeated one is a mistake (its result would be
    computed twice, or overwrite itself), not a request."""
    repeated = sorted({i for i in items if list(items).count(i) > 1})
    if repeated:
        raise ConfigError(f"{option}: {', '.join(repeated)} given more than once")
    return list(items)


def comma_list(option: str, text: str, columns: bool = False) -> list[str]:
    """The comma-separated items of ``option`` (``a,b,c``), each once, none empty (``a,,b``)."""
    items = [item.strip() for item in text.split(",")]
    if not all(items):
        raise ConfigError(f"{option}: an empty item in {text[:80]!r}")
    if columns:
        items = [column_name(option, item) for item in items]
    return unique(option, items)

