"""One entry point for every point cloud format: ``read``, ``write`` and ``iter_chunks``.

``read(path, format=None, **spec)`` returns a canonical ``pyarrow.Table`` (see
``pcss.io.canonical``) whatever the file format; the format is inferred from the extension
unless given. ``spec`` carries format options (a PLY field map, a text column spec, a KITTI
learning map...) plus two generic ones applied here for every format:

- ``offset``: three numbers subtracted from x, y, z (in float64) and recorded in the metadata;
- ``unit``: the coordinate unit recorded in the metadata (readers do not rescale; converters do).

Each format lives in its own module with ``read_<fmt>(path, **spec)`` and optionally
``write_<fmt>(table, path, **opts)`` and ``iter_<fmt>(path, chunk_points, **spec)``; modules
are imported lazily so a missing optional dependency only affects its own format.
"""

from __future__ import annotations

import contextlib
import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence

from pcss.errors import CloudFormatError, ConfigError

if TYPE_CHECKING:
    import numpy as np
    import pyarrow as pa

    from pcss.io.canonical import concat, make_table, metadata, update_metadata, validate, with_metadata

# Re-exported from pcss.io.canonical on first use (``__getattr__``): importing pcss.io (for
# FORMATS, say, in the command line's parser) loads neither numpy nor pyarrow.
_CANONICAL = ("make_table", "metadata", "update_metadata", "with_metadata", "validate", "concat")

__all__ = ["read", "read_xyz", "write", "iter_chunks", "infer_format", "write_errors", "FORMATS",
           "make_table", "metadata", "update_metadata", "with_metadata", "validate", "concat"]

# format name -> (module, file suffixes). Suffix matching is on the lower-cased full name.
FORMATS: dict[str, tuple[str, tuple[str, ...]]] = {
    "parquet": ("pcss.io.parquet", (".parquet",)),
    "las": ("pcss.io.las", (".las", ".laz")),
    "ply": ("pcss.io.ply", (".ply",)),
    "kitti": ("pcss.io.kitti", (".bin",)),
    "oakland": ("pcss.io.ascii", (".xyz_label_conf",)),
    "vaihingen": ("pcss.io.ascii", (".pts", ".pts.gz")),
    "text": ("pcss.io.ascii", (".txt", ".csv", ".xyz", ".asc", ".txt.gz", ".csv.gz")),
}


def __getattr__(name: str) -> Any:
    if name in _CANONICAL:
        from pcss.io import canonical

        return getattr(canonical, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@contextlib.contextmanager
def write_errors(path: str | Path, what: str, *errors: type[BaseException]) -> Iterator[None]:
    """A write that fails inside (any OSError: a full disk, a quota...; or one of ``errors``)
    raises CloudFormatError naming ``path``, the target, not the temporary file the library
    had open (whose name the library's error carries, if any). Use it inside ``atomic_path``,
    which then removes the partial temporary file."""
    try:
        yield
    except CloudFormatError:
        raise
    except (OSError, *errors) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        if not isinstance(exc, OSError):   # e.g. lazrs: "IoError: Failed to call write"
            reason += _full_disk(path)
        raise CloudFormatError(path, f"cannot write {what} ({reason})") from exc


def _full_disk(path: str | Path) -> str:
    """A note when the target's disk is (all but) full: some libraries' errors drop the
    operating system's "No space left on device"."""
    import shutil

    try:
        free = shutil.disk_usage(Path(path).parent).free
    except OSError:
        return ""
    return f"; the disk is full: {free} bytes free" if free < (1 << 20) else ""


def infer_format(path: str | Path) -> str:
    name = Path(path).name.lower()
    # Longest suffix first, so ".pts.gz" wins over ".gz"-less guesses.
    candidates = sorted(((s, f) for f, (_, sufs) in FORMATS.items() for s in sufs), key=lambda p: -len(p[0]))
    for suffix, fmt in candidates:
        if name.endswith(suffix):
            return fmt
    raise CloudFormatError(path, f"cannot tell the format from the file name; pass format= one of {sorted(FORMATS)}")


def _function(fmt: str, prefix: str, path: Any) -> Callable | None:
    if fmt not in FORMATS:
        raise CloudFormatError(path, f"unknown format {fmt!r}; known: {sorted(FORMATS)}")
    module = importlib.import_module(FORMATS[fmt][0])
    return getattr(module, f"{prefix}_{fmt}", None)


def _located(path: str | Path, format: str | None, prefix: str) -> tuple[Path, str, Callable | None]:
    """The existing file, its format and the format's ``<prefix>_<fmt>`` function (or None)."""
    from pcss.io.inputs import input_file

    path = input_file(path)   # before any library opens it: a named pipe would hang the read
    fmt = format or infer_format(path)
    return path, fmt, _function(fmt, prefix, path)


def read(path: str | Path, format: str | None = None, *, offset: Sequence[float] | None = None,
         unit: str | None = None, **spec: Any) -> pa.Table:
    """Read any supported point cloud file into a canonical table (see module docstring)."""
    path, fmt, reader = _located(path, format, "read")
    table = reader(path, **spec)
    return _finish(table, path, offset, unit)


def read_xyz(path: str | Path, format: str | None = None, *,
             intensity: bool = False) -> tuple[np.ndarray, np.ndarray | None, dict[str, Any]]:
    """``read``'s coordinates as one (N, 3) float64 array, its intensity (float32; None if not
    asked for or the cloud has none) and its metadata, with ``read``'s checks and errors.

    Formats with an ``xyz_<fmt>`` reader (LAS/LAZ) build no table (for ``pcss features``,
    which needs nothing else); the others are read whole.
    """
    path, fmt, direct = _located(path, format, "xyz")
    if direct is not None:
        return direct(path, intensity)
    from pcss.io.canonical import coordinates

    return coordinates(read(path, fmt), intensity)


def iter_chunks(path: str | Path, format: str | None = None, chunk_points: int = 1_000_000, *,
                offset: Sequence[float] | None = None, unit: str | None = None,
                **spec: Any) -> Iterator[pa.Table]:
    """Yield the cloud as canonical tables of at most `chunk_points` rows, in file order.

    Formats with a streaming reader (LAS/LAZ) never hold the whole file; the others are read
    whole and sliced (their files are small enough: text and PLY tiles, single scans).
    """
    path, fmt, streamer = _located(path, format, "iter")
    if streamer is not None:
        for chunk in streamer(path, chunk_points, **spec):
            yield _finish(chunk, path, offset, unit)
        return
    from pcss.io.canonical import metadata, with_metadata

    table = read(path, fmt, offset=offset, unit=unit, **spec)
    for start in range(0, max(table.num_rows, 1), chunk_points):
        yield with_metadata(table.slice(start, chunk_points), metadata(table))


def write(table: pa.Table, path: str | Path, format: str | None = None, **opts: Any) -> None:
    """Write a canonical table atomically in the format named or implied by `path`."""
    fmt = format or infer_format(path)
    writer = _function(fmt, "write", path)
    if writer is None:
        raise CloudFormatError(path, f"format {fmt!r} can be read but not written")
    from pcss.io.canonical import validate

    validate(table, path)
    writer(table, Path(path), **opts)


def _finish(table: pa.Table, path: Path, offset: Sequence[float] | None, unit: str | None) -> pa.Table:
    import math

    from pcss.io.canonical import arrow_array, metadata, numpy_values, validate, with_metadata
    from pcss.io.own_metadata import KNOWN_UNITS

    meta = metadata(table, path)
    if meta.get("source") is None:
        meta["source"] = str(path)
    if unit is not None:   # recorded only as a unit that a later read of the file accepts
        if unit.strip().lower() not in KNOWN_UNITS:
            raise ConfigError(f"unit {unit!r} is not a known unit; known: {list(KNOWN_UNITS)}")
        meta["unit"] = unit.strip().lower()
    if offset is not None:
        offset = [float(v) for v in offset]
        if len(offset) != 3 or not all(map(math.isfinite, offset)):
            raise CloudFormatError(path, f"offset must be three finite numbers, got {offset}")
        _check_offset(path, offset, meta.get("offset") or [0.0, 0.0, 0.0])
        for axis, value in zip("xyz", offset):
            if value:
                i = table.column_names.index(axis)
                shifted = numpy_values(table.column(axis)) - value
                table = table.set_column(i, axis, arrow_array(shifted))
        previous = meta.get("offset") or [0.0, 0.0, 0.0]
        meta["offset"] = [p + o for p, o in zip(previous, offset)]
    table = with_metadata(table, meta)
    return validate(table, path)


def _check_offset(path: Path, offset: Sequence[float], previous: Sequence[float]) -> None:
    """ConfigError unless the offset, and the one it makes in the metadata (the file's own plus
    it), are within the bound that a later read accepts (``pcss.io.own_metadata.MAX_OFFSET``)."""
    from pcss.io.own_metadata import MAX_OFFSET

    total = [p + o for p, o in zip(previous, offset)]
    if any(abs(v) > MAX_OFFSET for v in offset):
        raise ConfigError(f"offset: each of x, y, z must be at most {MAX_OFFSET:g} in size, got {list(offset)}")
    if any(abs(v) > MAX_OFFSET for v in total):
        raise ConfigError(f"offset: {list(offset)} plus the offset {list(previous)} of {path} is {total}, "
                          f"beyond the {MAX_OFFSET:g} an offset may be")
