"""Extracting downloaded archives (zip, tar[.gz|.bz2|.xz], .gz, 7z, or a plain file) atomically.

Members are first written to a temporary folder beside the destination; only when the whole
archive has been read without error are they moved (renamed, same file system) into place. A
corrupt archive therefore fails with its name and leaves the destination as it was. While the
move runs, a ``.pcss-extracting-<archive>`` marker sits in the dataset's raw folder so that nobody takes
a half-moved folder as complete (pcss.datasets.download.raw_files checks it).

Member names are normalised before use: backslashes are folder separators (Oakland's zips were
written on Windows with ``training\\oakland_...``; Python's own zipfile would make one file of
that name), and absolute names, drive letters and ``..`` are refused (path traversal). Links
and devices are refused, in zip (Unix mode bits), tar and 7z alike: datasets need regular files
only. Before anything is written, every member's path is checked against the others (two members
on one path, or a file where another member needs a folder) and against the destination (a
symbolic link there is never followed, a folder is never replaced by a file): each is an
ArchiveError naming the member. ``anchors`` cut each member's path so it starts at the first
component matching one of the glob patterns, so an unknown top folder in an archive
(``Rellis-3D/``, ``SemanticPOSS_dataset/``...) does not change where the files land.

Size limits (a zip bomb must not fill the disk): one archive may expand to at most `max_bytes`,
and to at most `max_ratio` times its own size once past `RATIO_FREE_BYTES`. The members' declared
sizes are checked before anything is written, and the bytes actually written are counted while
streaming (headers can lie), so an extraction stops at the limit, not after it.
"""

from __future__ import annotations

import fnmatch
import gzip
import os
import shutil
import stat
import tarfile
import tempfile
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import IO, Callable, Iterable

from pcss.datasets.download import EXTRACTING_PREFIX
from pcss.errors import ArchiveError

COPY_BYTES = 1 << 20
# suffix -> format; the longest matching suffix wins.
SUFFIXES = {".zip": "zip", ".7z": "7z", ".tar": "tar", ".tar.gz": "tar", ".tgz": "tar",
            ".tar.bz2": "tar", ".tbz2": "tar", ".tar.xz": "tar", ".txz": "tar", ".gz": "gz"}
FORMATS = ("zip", "tar", "gz", "7z", "file")
# The largest thesis archives expand to tens of GB (RELLIS-3D's scans zip is about 14 GB, and
# SemanticKITTI's velodyne zip 80 GB); point clouds compress 2-10 times. Output below
# RATIO_FREE_BYTES cannot fill a disk, so tiny, very compressible archives (test fixtures,
# split lists) are not held to the ratio.
MAX_BYTES = 200 * 1024**3
MAX_RATIO = 100.0
RATIO_FREE_BYTES = 64 * 1024**2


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
            marker_dir: str | Path | None = None, max_bytes: int = MAX_BYTES,
            max_ratio: float = MAX_RATIO) -> list[str]:
    """Extract `archive` into `dest` (merged with what is there); return the files, relative.

    `marker_dir` (default `dest`) receives the in-progress marker: the dataset's raw root when
    `dest` is a folder below it, because that is where readiness is checked. `progress` gets the
    bytes written, chunk by chunk. `max_bytes` and `max_ratio` bound what the archive may expand
    to (the run config's ``extraction:``); past them nothing is extracted.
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
        budget = _Budget(archive, max_bytes, max_ratio, progress or (lambda n: None))
        _READERS[fmt](_Job(archive, staging, dest, tuple(anchors), budget))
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


class _Budget:
    """The bytes one archive may still expand to: checked on the declared sizes before writing,
    and on every chunk actually written, before it reaches the disk."""

    def __init__(self, archive: Path, max_bytes: int, max_ratio: float, progress: Callable[[int], None]):
        size = archive.stat().st_size
        by_ratio = max(RATIO_FREE_BYTES, int(max_ratio * size))
        self.archive, self.progress, self.used = archive, progress, 0
        self.limit = min(max_bytes, by_ratio)
        self.why = (f"extraction.max_bytes {max_bytes:,}" if max_bytes <= by_ratio else
                    f"extraction.max_ratio {max_ratio:g} times the archive's {size:,} bytes")

    def declared(self, sizes: Iterable[tuple[str, int]]) -> None:
        total = 0
        for name, size in sizes:
            total += size
            if total > self.limit:
                raise self.over(name, f"the declared sizes reach {total:,} bytes")

    def take(self, name: str, n: int) -> None:
        self.used += n
        if self.used > self.limit:
            raise self.over(name, f"more than {self.limit:,} bytes were decompressed")
        self.progress(n)

    def over(self, name: str, what: str) -> ArchiveError:
        return ArchiveError(self.archive, f"member {name!r}: {what}, over the limit of "
                                          f"{self.limit:,} bytes ({self.why}); nothing was extracted")


@dataclass
class _Job:
    """One extraction: where members are staged, where they will land, and the size budget."""

    archive: Path
    staging: Path
    dest: Path
    anchors: tuple[str, ...]
    budget: _Budget
    checked: set[Path] = field(default_factory=set)  # destination folders already seen safe

    def plan(self, files: list[tuple[str, PurePosixPath]]) -> None:
        """Refuse clashing member paths, links and type clashes in `dest`, before any write."""
        owner: dict[PurePosixPath, str] = {}
        for name, rel in files:
            if rel in owner:
                raise ArchiveError(self.archive, f"members {owner[rel]!r} and {name!r} both extract "
                                                 f"to {rel}; nothing was extracted")
            owner[rel] = name
        for name, rel in files:
            for folder in list(rel.parents)[:-1]:
                if folder in owner:
                    raise ArchiveError(self.archive, f"member {name!r} needs a folder {folder} where "
                                                     f"member {owner[folder]!r} is a file; nothing was extracted")
            self._check_destination(name, rel)

    def _check_destination(self, name: str, rel: PurePosixPath) -> None:
        for folder in reversed(list(rel.parents)[:-1]):
            path = self.dest / folder
            if path in self.checked:
                continue
            if path.is_symlink() or (path.exists() and not path.is_dir()):
                raise self._in_the_way(name, path, "a folder")
            self.checked.add(path)
        path = self.dest / rel
        if path.is_symlink() or path.is_dir():
            raise self._in_the_way(name, path, "a file")

    def _in_the_way(self, name: str, path: Path, needed: str) -> ArchiveError:
        kind = "a symbolic link (not followed)" if path.is_symlink() else ("a folder" if path.is_dir() else "a file")
        return ArchiveError(self.archive, f"member {name!r} needs {needed} at {path}, but {kind} is "
                                          f"there; remove it and run again; nothing was extracted")

    def write(self, stream: IO[bytes], name: str, rel: PurePosixPath) -> None:
        target = self.staging / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        with open(target, "wb") as out:
            while block := stream.read(COPY_BYTES):
                self.budget.take(name, len(block))
                out.write(block)


def _not_regular(archive: Path, name: str, kind: str) -> ArchiveError:
    return ArchiveError(archive, f"member {name!r} is a link or device ({kind}); only regular files "
                                 f"are extracted; nothing was extracted")


def _corrupt(archive: Path, kind: str, exc: BaseException) -> ArchiveError:
    return ArchiveError(archive, f"corrupt or unreadable {kind} archive ({exc or type(exc).__name__})")


# ---------------------------------------------------------------------------------------------
# one reader per format: archive -> files under staging


def _zip(job: _Job) -> None:
    try:
        with zipfile.ZipFile(job.archive) as zf:
            infos = zf.infolist()
            paths = [member_path(i.filename, job.archive, job.anchors) for i in infos]  # all checked first
            files = [(i, rel) for i, rel in zip(infos, paths)
                     if rel is not None and not i.filename.endswith(("/", "\\"))]
            for info, _ in files:
                _zip_regular(job.archive, info)
            job.plan([(i.filename, rel) for i, rel in files])
            job.budget.declared((i.filename, i.file_size) for i, _ in files)
            for info, rel in files:
                with zf.open(info) as stream:
                    job.write(stream, info.filename, rel)
    except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError) as exc:
        raise _corrupt(job.archive, "zip", exc) from None


def _zip_regular(archive: Path, info: zipfile.ZipInfo) -> None:
    """Zip keeps a member's Unix type in the high bits of external_attr (0 where none was kept)."""
    mode = info.external_attr >> 16
    if stat.S_IFMT(mode) not in (0, stat.S_IFREG, stat.S_IFDIR):
        raise _not_regular(archive, info.filename, "a symbolic link" if stat.S_ISLNK(mode) else "a special file")


def _tar(job: _Job) -> None:
    try:
        with tarfile.open(job.archive, mode="r:*") as tf:
            members = tf.getmembers()
            paths = [member_path(m.name, job.archive, job.anchors) for m in members]
            files = [(m, rel) for m, rel in zip(members, paths) if rel is not None and not m.isdir()]
            for member, _ in files:
                if not member.isfile():
                    raise _not_regular(job.archive, member.name, "a link" if member.issym() or member.islnk()
                                       else "a special file")
            job.plan([(m.name, rel) for m, rel in files])
            job.budget.declared((m.name, m.size) for m, _ in files)
            for member, rel in files:
                job.write(tf.extractfile(member), member.name, rel)
    except (tarfile.TarError, zlib.error, EOFError, OSError) as exc:
        raise _corrupt(job.archive, "tar", exc) from None


def _gz(job: _Job) -> None:
    """A single gzipped file: ``name.ext.gz`` -> ``name.ext`` (its size is only known by reading)."""
    name = job.archive.name[: -len(".gz")]
    job.plan([(name, PurePosixPath(name))])
    try:
        with gzip.open(job.archive, "rb") as stream:
            job.write(stream, name, PurePosixPath(name))
    except (gzip.BadGzipFile, zlib.error, EOFError, OSError) as exc:
        raise _corrupt(job.archive, "gzip", exc) from None


def _7z(job: _Job) -> None:
    try:
        import py7zr  # only 7z archives need it
    except ImportError:
        raise ArchiveError(job.archive, "7z archives need the py7zr package (see environment.lock)") from None

    raw = job.staging / ".7z"
    try:
        # py7zr writes the files itself; its max_extract_size counts the bytes it decompresses.
        with py7zr.SevenZipFile(job.archive, max_extract_size=job.budget.limit) as sz:
            _7z_plan(job, sz.list())
            sz.extractall(path=raw)
    except py7zr.exceptions.DecompressionBombError:
        raise job.budget.over("(while decompressing)", f"more than {job.budget.limit:,} bytes were "
                                                        f"decompressed") from None
    except (py7zr.exceptions.ArchiveError, py7zr.exceptions.AbsolutePathError,
            py7zr.exceptions.PasswordRequired, zlib.error, EOFError, OSError) as exc:
        raise _corrupt(job.archive, "7z", exc) from None
    _relocate(raw, job)
    shutil.rmtree(raw)


def _7z_plan(job: _Job, infos: list) -> None:
    """Names, types, clashes and declared sizes, before py7zr writes anything."""
    files = []
    for info in infos:
        rel = member_path(info.filename, job.archive, job.anchors)
        if info.is_symlink or not (info.is_file or info.is_directory):
            raise _not_regular(job.archive, info.filename, "a link" if info.is_symlink else "a special file")
        if rel is not None and not info.is_directory:
            files.append((info, rel))
    job.plan([(i.filename, rel) for i, rel in files])
    job.budget.declared((i.filename, i.uncompressed) for i, _ in files)


def _relocate(raw: Path, job: _Job) -> None:
    """Move files extracted under `raw` to their normalised, anchored paths under `staging`."""
    for path in sorted(raw.rglob("*")):
        if path.is_symlink() or not (path.is_file() or path.is_dir()):
            raise _not_regular(job.archive, str(path.relative_to(raw)), "found after extraction")
        if path.is_file():
            target = job.staging / member_path(str(path.relative_to(raw)), job.archive, job.anchors)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(path, target)
            job.budget.progress(target.stat().st_size)


def _file(job: _Job) -> None:
    """Not an archive: the file itself is the raw file (a hard link where possible, else a copy).

    No size limit: the file is already on this disk at its full size."""
    job.plan([(job.archive.name, PurePosixPath(job.archive.name))])
    target = job.staging / job.archive.name
    try:
        os.link(job.archive, target)
    except OSError:
        shutil.copyfile(job.archive, target)
    job.budget.progress(target.stat().st_size)


_READERS = {"zip": _zip, "tar": _tar, "gz": _gz, "7z": _7z, "file": _file}
