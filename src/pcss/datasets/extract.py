"""Extracting downloaded archives (zip, tar[.gz|.bz2|.xz], .gz, 7z, or a plain file) atomically.

Members are first written to a temporary folder beside the destination; only when the whole
archive has been read without error are they moved (renamed, same file system) into place. A
corrupt archive therefore fails with its name and leaves the destination as it was. While the
move runs, a ``.pcss-extracting-<archive>`` marker sits in the dataset's raw folder so that nobody takes
a half-moved folder as complete (pcss.datasets.download.raw_files checks it).

Member names are normalised before use: backslashes are folder separators (Oakland's zips were
written on Windows with ``training\\oakland_...``; Python's own zipfile would make one file of
that name), and absolute names, drive letters and ``..`` are refused (path traversal). Links
and devices are refused: datasets need regular files only. ``anchors`` cut each member's path
so it starts at the first component matching one of the glob patterns, so an unknown top
folder in an archive (``Rellis-3D/``, ``SemanticPOSS_dataset/``...) does not change where the
files land.
"""

from __future__ import annotations

import fnmatch
import gzip
import os
import shutil
import tarfile
import tempfile
import zipfile
import zlib
from pathlib import Path, PurePosixPath
from typing import Callable, Iterable

from pcss.datasets.download import EXTRACTING_PREFIX
from pcss.errors import ArchiveError

COPY_BYTES = 1 << 20
# suffix -> format; the longest matching suffix wins.
SUFFIXES = {".zip": "zip", ".7z": "7z", ".tar": "tar", ".tar.gz": "tar", ".tgz": "tar",
            ".tar.bz2": "tar", ".tbz2": "tar", ".tar.xz": "tar", ".txz": "tar", ".gz": "gz"}
FORMATS = ("zip", "tar", "gz", "7z", "file")


def archive_format(name: str) -> str:
    """zip, tar, gz or 7z from the file name; "file" (copied as is) for anything else."""
    lower = name.lower()
    for suffix in sorted(SUFFIXES, key=len, reverse=True):
        if lower.endswith(suffix):
            return SUFFIXES[suffix]
    return "file"


def member_path(name: str, archive: Path, anchors: Iterable[str] = ()) -> PurePosixPath | None:
    """The safe relative path of a member (None for the archive's root folder entry)."""
    parts = [p for p in name.replace("\\", "/").split("/") if p not in ("", ".")]
    if name.startswith(("/", "\\")) or (parts and len(parts[0]) == 2 and parts[0][1] == ":") \
            or ".." in parts:
        raise ArchiveError(archive, f"unsafe member name {name!r} (absolute or leaving the "
                                    f"destination); nothing was extracted")
    for i, part in enumerate(parts):
        if any(fnmatch.fnmatchcase(part, pattern) for pattern in anchors):
            parts = parts[i:]
            break
    return PurePosixPath(*parts) if parts else None


def extract(archive: str | Path, dest: str | Path, format: str | None = None,
            anchors: Iterable[str] = (), progress: Callable[[int], None] | None = None,
            marker_dir: str | Path | None = None) -> list[str]:
    """Extract `archive` into `dest` (merged with what is there); return the files, relative.

    `marker_dir` (default `dest`) receives the in-progress marker: the dataset's raw root when
    `dest` is a folder below it, because that is where readiness is checked.
    """
    archive, dest = Path(archive), Path(dest)
    fmt = format or archive_format(archive.name)
    if fmt not in _READERS:
        raise ArchiveError(archive, f"unknown archive format {fmt!r}; known: {list(FORMATS)}")
    if not archive.is_file():
        raise ArchiveError(archive, "archive does not exist")
    dest.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".extract-{archive.name}-", dir=dest.parent))
    try:
        _READERS[fmt](archive, staging, tuple(anchors), progress or (lambda n: None))
        return _move_into(staging, dest, Path(marker_dir or dest) / f"{EXTRACTING_PREFIX}{archive.name}")
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _move_into(staging: Path, dest: Path, marker: Path) -> list[str]:
    files = sorted(p for p in staging.rglob("*") if p.is_file())
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.touch()
    try:
        for path in files:
            target = dest / path.relative_to(staging)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(path, target)
    finally:
        marker.unlink(missing_ok=True)
    return [str(p.relative_to(staging)) for p in files]


def _write(stream, target: Path) -> int:
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target, "wb") as out:
        shutil.copyfileobj(stream, out, COPY_BYTES)
    return target.stat().st_size


def _corrupt(archive: Path, kind: str, exc: BaseException) -> ArchiveError:
    return ArchiveError(archive, f"corrupt or unreadable {kind} archive ({exc or type(exc).__name__})")


# ---------------------------------------------------------------------------------------------
# one reader per format: archive -> files under staging


def _zip(archive: Path, staging: Path, anchors: tuple[str, ...], progress: Callable[[int], None]) -> None:
    try:
        with zipfile.ZipFile(archive) as zf:
            infos = zf.infolist()
            paths = [member_path(i.filename, archive, anchors) for i in infos]  # all checked first
            for info, rel in zip(infos, paths):
                if rel is None or info.filename.endswith(("/", "\\")):
                    continue
                with zf.open(info) as stream:
                    progress(_write(stream, staging / rel))
    except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError) as exc:
        raise _corrupt(archive, "zip", exc) from None


def _tar(archive: Path, staging: Path, anchors: tuple[str, ...], progress: Callable[[int], None]) -> None:
    try:
        with tarfile.open(archive, mode="r:*") as tf:
            members = tf.getmembers()
            paths = [member_path(m.name, archive, anchors) for m in members]
            for member, rel in zip(members, paths):
                if member.isdir() or rel is None:
                    continue
                if not member.isfile():
                    raise ArchiveError(archive, f"member {member.name!r} is a link or device; "
                                                f"only regular files are extracted")
                progress(_write(tf.extractfile(member), staging / rel))
    except (tarfile.TarError, zlib.error, EOFError, OSError) as exc:
        raise _corrupt(archive, "tar", exc) from None


def _gz(archive: Path, staging: Path, anchors: tuple[str, ...], progress: Callable[[int], None]) -> None:
    """A single gzipped file: ``name.ext.gz`` -> ``name.ext``."""
    try:
        with gzip.open(archive, "rb") as stream:
            progress(_write(stream, staging / archive.name[: -len(".gz")]))
    except (gzip.BadGzipFile, zlib.error, EOFError, OSError) as exc:
        raise _corrupt(archive, "gzip", exc) from None


def _7z(archive: Path, staging: Path, anchors: tuple[str, ...], progress: Callable[[int], None]) -> None:
    try:
        import py7zr  # only 7z archives need it
    except ImportError:
        raise ArchiveError(archive, "7z archives need the py7zr package (see environment.lock)") from None

    raw = staging / ".7z"
    try:
        with py7zr.SevenZipFile(archive) as sz:
            names = sz.getnames()
            for name in names:
                member_path(name, archive, ())  # refuse unsafe names before anything is written
            sz.extractall(path=raw)
    except (py7zr.exceptions.ArchiveError, py7zr.exceptions.AbsolutePathError,
            py7zr.exceptions.PasswordRequired, zlib.error, EOFError, OSError) as exc:
        raise _corrupt(archive, "7z", exc) from None
    _relocate(raw, staging, archive, anchors, progress)
    shutil.rmtree(raw)


def _relocate(raw: Path, staging: Path, archive: Path, anchors: tuple[str, ...],
              progress: Callable[[int], None]) -> None:
    """Move files extracted under `raw` to their normalised, anchored paths under `staging`."""
    for path in sorted(raw.rglob("*")):
        if path.is_symlink() or not (path.is_file() or path.is_dir()):
            raise ArchiveError(archive, f"member {path.relative_to(raw)} is a link or device; "
                                        f"only regular files are extracted")
        if path.is_file():
            rel = member_path(str(path.relative_to(raw)), archive, anchors)
            target = staging / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(path, target)
            progress(target.stat().st_size)


def _file(archive: Path, staging: Path, anchors: tuple[str, ...], progress: Callable[[int], None]) -> None:
    """Not an archive: the file itself is the raw file (a hard link where possible, else a copy)."""
    target = staging / archive.name
    try:
        os.link(archive, target)
    except OSError:
        shutil.copyfile(archive, target)
    progress(target.stat().st_size)


_READERS = {"zip": _zip, "tar": _tar, "gz": _gz, "7z": _7z, "file": _file}
