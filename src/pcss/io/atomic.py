"""Atomic file writes: a temp file beside the target, renamed into place only on success.

A failed or interrupted write therefore never leaves a file that a later step would take as
complete, and never clobbers a good file that was already there.

Temporary names: ``.{stem}.{host}.{slot}.tmp{suffix}`` beside the target, e.g.
``.tile_3.5f2a9c01.0.tmp.parquet``. The suffix is the target's, so that libraries which choose
a format (or LAZ compression) from the extension behave as on the real name. The stem is cut
(and a hash of the whole name put after it) so that the name stays within the 255 bytes a file
system allows a name.

A process killed outright (SIGKILL, the out-of-memory killer, a cluster's time limit) leaves its
temporary file behind, tens of MB. The next write of the same target on the same host takes
such a file over and empties it. Whether a temporary file is still being written is told by a
lock, not a process id: its writer holds an exclusive ``flock`` on it from creation to rename,
and the kernel drops the lock when the process dies, however it dies (a pid can be reused; a
lock cannot be left behind). A temporary file whose lock is held is left alone (another write
of the same target is running: it takes the next slot). Names carry a hash of the host name, so
that hosts sharing a file system (a cluster) never touch each other's files, whose locks they
may not see. Where locks do not work (the file system refuses them), a unique name is used and
nothing is cleaned. Temporary files of other targets are never touched, nor those named as
before this scheme (``.{stem}.{random}.tmp{suffix}``: nothing tells whether they are live).
"""

from __future__ import annotations

import contextlib
import errno
import glob
import hashlib
import json
import math
import os
import shutil
import socket
import stat
import tempfile
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

try:
    import fcntl
except ImportError:   # not a POSIX system: unique temporary names, nothing cleaned
    fcntl = None

NAME_MAX = 255     # bytes in one name of a path (ext4, XFS, Btrfs, tmpfs, NFS)
_SLOTS = 8         # concurrent writes of one target that get a slot (more get a unique name)
_TAG = 8           # characters of the slot tag (a slot number, or mkstemp's random 8)
_MAX_SUFFIX = 32   # bytes of the target's suffix kept (no format's extension is longer)


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto `target` on success.

    The temporary file keeps the target's suffix (see the module docstring for its name and for
    what happens to one that a killed process left behind).
    """
    target = Path(target)
    if target.is_dir():
        raise IsADirectoryError(errno.EISDIR, "the output is a folder, not a file", str(target))
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp_path, lock = _claim(target)
    try:
        yield tmp_path
        # the file is created 0600; give the result the permissions a plain open() would.
        if tmp_path.is_file():
            os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    finally:
        if lock is not None:   # after the rename or the unlink: the lock guards the name until then
            os.close(lock)


@contextlib.contextmanager
def atomic_dir(target: str | Path) -> Iterator[Path]:
    """Yield a new empty folder beside `target`; on success it takes `target`'s name (a folder
    already there is replaced), so that `target` only ever exists whole.

    For outputs that are a folder of files (a group of feature tables). The temporary folder is
    ``.{name}.{host}.dir<random>.tmp``; its writer holds the lock of a ``.lock`` file in it until
    the rename, so a folder that a killed process left behind is told from a live one and
    removed by the next write of the same target on the same host."""
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, "the output is a file, not a folder", str(target))
    target.parent.mkdir(parents=True, exist_ok=True)
    prefix, _ = _name_parts(target)
    _remove_stale_dirs(target.parent, prefix + "dir")
    tmp = Path(tempfile.mkdtemp(prefix=prefix + "dir", suffix=".tmp", dir=target.parent))
    lock = None
    try:
        with contextlib.suppress(_NoLocks):
            lock = _lock(tmp / ".lock", create=True)
        yield tmp
        (tmp / ".lock").unlink(missing_ok=True)
        os.chmod(tmp, 0o777 & ~_umask())
        _replace_dir(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        if lock is not None:
            os.close(lock)


def _replace_dir(new: Path, target: Path) -> None:
    """Rename ``new`` onto ``target``; an existing ``target`` is moved aside first and removed
    after (a folder cannot be renamed onto a folder that is not empty)."""
    if not target.is_dir():
        os.replace(new, target)
        return
    old = Path(tempfile.mkdtemp(prefix=_name_parts(target)[0] + "old", suffix=".tmp", dir=target.parent))
    os.replace(target, old / target.name)
    os.replace(new, target)
    shutil.rmtree(old, ignore_errors=True)


def _remove_stale_dirs(parent: Path, prefix: str) -> None:
    """Remove the temporary folders named ``prefix*.tmp`` whose lock no live process holds."""
    for stale in parent.glob(f"{glob.escape(prefix)}*.tmp"):
        try:
            lock = _lock(stale / ".lock", create=False)
        except _NoLocks:
            return
        if lock is not None:
            shutil.rmtree(stale, ignore_errors=True)
            os.close(lock)


def temporary_name(target: str | Path, tag: str) -> str:
    """The temporary name of ``target`` for slot ``tag`` (at most ``_TAG`` characters)."""
    prefix, suffix = _name_parts(Path(target))
    return f"{prefix}{tag}{suffix}"


def _name_parts(target: Path) -> tuple[str, str]:
    """(``.{stem}.{host}.``, ``.tmp{suffix}``), the stem cut to fit ``NAME_MAX`` bytes."""
    suffix = target.suffix if len(target.suffix.encode()) <= _MAX_SUFFIX else ""
    stem = target.name[:len(target.name) - len(suffix)] if suffix else target.name
    tail = f".tmp{suffix}"
    room = NAME_MAX - len(f"..{_host()}.".encode()) - _TAG - len(tail.encode())
    if len(stem.encode()) > room:   # cut, and tell apart the names that share the cut part
        digest = hashlib.blake2b(target.name.encode("utf-8", "surrogateescape"), digest_size=4).hexdigest()
        stem = _cut(stem, room - len(digest) - 1) + "~" + digest
    return f".{stem}.{_host()}.", tail


def _cut(text: str, size: int) -> str:
    """``text``'s longest start of at most ``size`` UTF-8 bytes (never half a character)."""
    return text.encode("utf-8", "surrogateescape")[:size].decode("utf-8", "ignore")


def _host() -> str:
    return hashlib.blake2b(socket.gethostname().encode(), digest_size=4).hexdigest()


class _NoLocks(Exception):
    """The file system refuses locks: no temporary file can be told live or stale."""


def _claim(target: Path) -> tuple[Path, int | None]:
    """A temporary path for ``target`` and the descriptor holding its lock (None: no lock).

    The first slot whose file is free or left by a dead process is taken (emptied); the other
    slots' files of dead processes are removed.
    """
    slots = [target.parent / temporary_name(target, str(i)) for i in range(_SLOTS)]
    try:
        for i, path in enumerate(slots):
            lock = _lock(path, create=True)
            if lock is not None:
                os.ftruncate(lock, 0)
                for other in slots[i + 1:]:
                    _remove_if_stale(other)
                return path, lock
    except _NoLocks:
        pass
    prefix, suffix = _name_parts(target)
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=target.parent)
    os.close(fd)
    return Path(tmp), None


def _remove_if_stale(path: Path) -> None:
    lock = _lock(path, create=False)
    if lock is not None:
        path.unlink(missing_ok=True)
        os.close(lock)


def _lock(path: Path, create: bool) -> int | None:
    """An open descriptor of the regular file ``path`` holding its exclusive lock; None when a
    live process holds the lock or the file is absent (``create=False``) or not to be opened."""
    if fcntl is None:
        raise _NoLocks
    for _ in range(3):   # the file may be renamed or removed between the open and the lock
        created, fd = _open(path, create)
        if fd is None:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:   # a live writer holds it
            os.close(fd)
            return None
        except OSError:
            os.close(fd)
            if created:
                path.unlink(missing_ok=True)
            raise _NoLocks from None
        if _still_at(fd, path):
            return fd
        os.close(fd)
    return None


def _open(path: Path, create: bool) -> tuple[bool, int | None]:
    """(whether it was created, a read-write descriptor of ``path`` or None). Never through a
    symbolic link: a link planted under a temporary name must not make us empty its target."""
    flags = os.O_RDWR | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    if create:
        with contextlib.suppress(FileExistsError):
            return True, os.open(path, flags | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        return False, os.open(path, flags)
    except OSError:   # absent, a link, another user's
        return False, None


def _still_at(fd: int, path: Path) -> bool:
    """Whether ``path`` is still the regular file open as ``fd``."""
    try:
        here = os.stat(path, follow_symlinks=False)
    except FileNotFoundError:
        return False
    mine = os.fstat(fd)
    return stat.S_ISREG(mine.st_mode) and (here.st_dev, here.st_ino) == (mine.st_dev, mine.st_ino)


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
    refuse_overwriting([output], inputs)


def refuse_overwriting(outputs: Iterable[str | Path], inputs: Iterable[str | Path | None]) -> None:
    """``refuse_overwriting_inputs`` for many outputs at once (a folder of scans and their labels):
    each output against every input, by real path (every link resolved, on either side, in any
    folder of the path) and by file identity, in one pass over each list."""
    from pcss.errors import ConfigError

    real: dict[str, str] = {}
    ident: dict[tuple[int, int], str] = {}
    for given in inputs:
        if given is None:
            continue
        real.setdefault(os.path.realpath(given), str(given))
        with contextlib.suppress(OSError):
            found = os.stat(given)
            ident.setdefault((found.st_dev, found.st_ino), str(given))
    for output in outputs:
        same = real.get(os.path.realpath(output))
        if same is None:
            with contextlib.suppress(OSError):
                found = os.stat(output)
                same = ident.get((found.st_dev, found.st_ino))
        if same is not None:
            raise ConfigError(f"{output}: the output is the input {same}; write to another file")
