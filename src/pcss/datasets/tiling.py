"""Square tiles with a buffer margin, written by streaming, and the stitch back.

A per-point result (features over a radius, a classifier's input) computed on each tile's core
points equals the one computed on the whole cloud, as long as the neighbourhood radius is at most
the tile's ``buffer``; and no step needs the whole cloud in memory.

The grid: cells of side ``size`` anchored at ``origin``; cell ``(ix, iy)`` (negative allowed) has
the core square ``[x0, x0 + size) x [y0, y0 + size)`` with ``x0 = origin_x + ix * size``
(half-open, so every point is in exactly one core). Its tile file holds every point with
``x0 - buffer <= x <= x0 + size + buffer`` and likewise in y. The bounds are closed: a point
exactly ``buffer`` from the core edge is kept, as a search "within radius r" (scipy's cKDTree,
pcss.features) counts a neighbour at distance exactly r. The kept region is the core square grown
by ``buffer``, corners included, so it contains every sphere (or vertical cylinder) of radius
``<= buffer`` centred on a core point.

Layout of a tiled output folder (``tile_stream``)::

    out_dir/
      {ix}_{iy}.parquet   one canonical cloud tile per cell with at least one core point: the
                          source's columns plus point_index (int64, index in the source stream)
                          and core (uint8, 1 for core points), rows in source order; metadata
                          = the source's plus "tile" (id, index, bounds, size, buffer, origin)
      manifest.json       written last: the folder is complete if and only if it exists

While it runs, per-tile rows wait in memory up to ``flush_points`` rows, then go to Arrow IPC
part files in a hidden ``out_dir/.tiling-*`` folder, which is removed whatever happens.
"""

from __future__ import annotations

import contextlib
import math
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.ipc as ipc

from pcss.errors import CloudFormatError
from pcss.io.atomic import write_json
from pcss.io.canonical import metadata, validate, with_metadata
from pcss.io.parquet import read_parquet, write_parquet
from pcss.io.tiles import MANIFEST, RESERVED, core_mask

__all__ = ["TileGrid", "tile_stream", "tile_file", "stitch", "DEFAULT_FLUSH_POINTS"]

DEFAULT_FLUSH_POINTS = 2_000_000
_TILE_FILE = re.compile(r"^-?\d+_-?\d+\.parquet$")
# Tile keys pack (ix, iy) into one int64 so a chunk is grouped by one sort.
_HALF = 2 ** 31

Progress = Callable[[str, int, "int | None"], None]


class TileGrid:
    """Cells of side `size` anchored at `origin` (x, y); ids are ``"{ix}_{iy}"``."""

    def __init__(self, size: float, origin: Sequence[float]):
        if not size > 0 or not math.isfinite(size):
            raise ValueError(f"tile size must be a positive number, got {size!r}")
        self.size = float(size)
        self.origin = (float(origin[0]), float(origin[1]))

    @classmethod
    def anchored(cls, size: float, x_min: float, y_min: float) -> "TileGrid":
        """A grid whose origin is (x_min, y_min) floored to a multiple of `size`."""
        size = float(size)
        return cls(size, (math.floor(x_min / size) * size, math.floor(y_min / size) * size))

    def edge(self, cell: np.ndarray | int, axis: int) -> np.ndarray | float:
        """Lower edge of cell index `cell` on `axis` (0: x, 1: y)."""
        return self.origin[axis] + np.asarray(cell, dtype=np.float64) * self.size

    def cells(self, values: np.ndarray, axis: int) -> np.ndarray:
        """Cell index of each coordinate, consistent with ``edge``: edge(i) <= v < edge(i + 1)."""
        cell = np.floor((values - self.origin[axis]) / self.size)
        if cell.size and max(-cell.min(), cell.max()) >= _HALF:
            raise ValueError(f"coordinates too far from the origin {self.origin} for tiles of {self.size}")
        cell = cell.astype(np.int64)
        # The division can round across an edge; fix those points against the edges themselves.
        cell -= values < self.edge(cell, axis)
        cell += values >= self.edge(cell + 1, axis)
        return cell

    def bounds(self, ix: int, iy: int) -> list[float]:
        """Core square of a cell as [x0, y0, x1, y1] (x1, y1 excluded from the core)."""
        return [float(self.edge(ix, 0)), float(self.edge(iy, 1)),
                float(self.edge(ix + 1, 0)), float(self.edge(iy + 1, 1))]

    @staticmethod
    def tile_id(ix: int, iy: int) -> str:
        return f"{int(ix)}_{int(iy)}"


def _key(ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
    return ix * (2 * _HALF) + (iy + _HALF)


def _unkey(key: int) -> tuple[int, int]:
    return int(key) >> 32, (int(key) & 0xFFFFFFFF) - _HALF


# --- streaming ----------------------------------------------------------------------------------


class _Spill:
    """Per-tile pieces held in memory up to `flush_points` rows, then written to part files.

    Each flush writes one Arrow IPC file holding the pending pieces of every tile, grouped by
    tile, and records which record batches belong to which tile, so a tile is later read back
    from all parts without scanning the others. Files are read with plain reads, not memory
    maps: mapped pages would count in the process's resident memory.
    """

    def __init__(self, folder: Path, flush_points: int):
        self.folder = folder
        self.flush_points = flush_points
        self.schema: pa.Schema | None = None
        self.pending: dict[int, list[pa.Table]] = {}
        self.pending_rows = 0
        self.max_pending_rows = 0
        self.parts: list[Path] = []
        self.index: dict[int, list[tuple[int, int, int]]] = {}  # key -> [(part, first batch, count)]

    def add(self, pieces: dict[int, pa.Table], rows: int) -> None:
        if self.pending_rows + rows > self.flush_points:
            self.flush()
        if rows > self.flush_points:
            # One chunk larger than the threshold goes straight to disk, never into the buffer.
            self._write({k: [t] for k, t in pieces.items()})
            return
        for key, piece in pieces.items():
            self.pending.setdefault(key, []).append(piece)
        self.pending_rows += rows
        self.max_pending_rows = max(self.max_pending_rows, self.pending_rows)

    def flush(self) -> None:
        if self.pending:
            self._write(self.pending)
        self.pending, self.pending_rows = {}, 0

    def _write(self, pieces: dict[int, list[pa.Table]]) -> None:
        part = len(self.parts)
        path = self.folder / f"part-{part:06d}.arrow"
        options = ipc.IpcWriteOptions(compression="lz4")
        written = 0
        with pa.OSFile(str(path), "wb") as sink, ipc.new_file(sink, self.schema, options=options) as out:
            for key, tables in pieces.items():
                first = written
                for table in tables:
                    for batch in table.to_batches():
                        out.write_batch(batch)
                        written += 1
                self.index.setdefault(key, []).append((part, first, written - first))
        self.parts.append(path)

    def tiles(self) -> Iterator[tuple[int, pa.Table]]:
        """Each tile's rows (in the order added), tile by tile in (ix, iy) order."""
        self.flush()
        files = [pa.OSFile(str(p), "rb") for p in self.parts]
        try:
            readers = [ipc.open_file(f) for f in files]
            for key in sorted(self.index):
                batches = [readers[part].get_batch(i)
                           for part, first, count in self.index[key] for i in range(first, first + count)]
                yield key, pa.Table.from_batches(batches, schema=self.schema)
        finally:
            for f in files:
                f.close()


def _split_chunk(chunk: pa.Table, grid: TileGrid, buffer: float, start: int) -> tuple[dict[int, pa.Table], int]:
    """Cut one chunk into per-tile pieces (core and buffer rows), each in source order."""
    coords = [chunk.column(c).to_numpy() for c in ("x", "y")]
    cells = [grid.cells(v, axis) for axis, v in enumerate(coords)]
    reach = math.ceil(buffer / grid.size) if buffer > 0 else 0
    rows, keys, core = [], [], []
    for dx, in_x in _neighbours(grid, coords[0], cells[0], buffer, reach, axis=0):
        for dy, in_y in _neighbours(grid, coords[1], cells[1], buffer, reach, axis=1):
            sel = np.flatnonzero(in_x & in_y)
            rows.append(sel)
            keys.append(_key(cells[0][sel] + dx, cells[1][sel] + dy))
            core.append(np.full(sel.size, dx == 0 and dy == 0, dtype=np.uint8))
    rows, keys, core = np.concatenate(rows), np.concatenate(keys), np.concatenate(core)
    order = np.lexsort((rows, keys))
    rows, keys, core = rows[order], keys[order], core[order]
    taken = chunk.take(pa.array(rows))
    taken = taken.append_column("point_index", pa.array(rows + start, type=pa.int64()))
    taken = taken.append_column("core", pa.array(core, type=pa.uint8()))
    cuts = np.concatenate(([0], np.flatnonzero(np.diff(keys)) + 1, [keys.size]))
    pieces = {int(keys[a]): taken.slice(a, b - a) for a, b in zip(cuts[:-1], cuts[1:]) if b > a}
    return pieces, int(rows.size)


def _neighbours(grid: TileGrid, values: np.ndarray, cells: np.ndarray, buffer: float,
                reach: int, axis: int) -> Iterator[tuple[int, np.ndarray]]:
    """(offset, mask) per cell offset: which points lie in that neighbour's buffered interval."""
    for d in range(-reach, reach + 1):
        if d == 0:
            yield 0, np.ones(values.size, dtype=bool)
            continue
        lo = grid.edge(cells + d, axis) - buffer
        hi = grid.edge(cells + d + 1, axis) + buffer
        yield d, (values >= lo) & (values <= hi)


class _Stats:
    """Running totals over the stream: point count and x/y/z extent."""

    def __init__(self) -> None:
        self.points = 0
        self.low = np.full(3, np.inf)
        self.high = np.full(3, -np.inf)

    def add(self, chunk: pa.Table) -> None:
        self.points += chunk.num_rows
        for i, c in enumerate(("x", "y", "z")):
            v = chunk.column(c).to_numpy()
            self.low[i] = min(self.low[i], v.min())
            self.high[i] = max(self.high[i], v.max())

    def bounds(self) -> list[float]:
        return [float(v) for v in (*self.low, *self.high)]


class _Reporter:
    """Progress of one stage, to tqdm (progress=True), a callback, or nowhere."""

    def __init__(self, progress: Progress | bool | None, stage: str, total: int | None):
        self.progress, self.stage, self.total, self.done = progress, stage, total, 0
        self.bar = None
        if progress is True:
            from tqdm import tqdm
            self.bar = tqdm(total=total, desc=f"tiling {stage}", unit=" " + stage, unit_scale=True)

    def advance(self, n: int) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
        elif callable(self.progress):
            self.progress(self.stage, self.done, self.total)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _check_schema(chunk: pa.Table, schema: pa.Schema | None, source: Any) -> None:
    plain = chunk.schema.remove_metadata()
    if schema is None:
        clash = [c for c in RESERVED if c in plain.names]
        if clash:
            raise CloudFormatError(source, f"column(s) {clash} are reserved for tiling")
    elif not plain.equals(schema):
        raise CloudFormatError(source, f"chunk columns {plain} differ from the first chunk's {schema}")


def _consume(chunks: Iterable[pa.Table], spill: _Spill, size: float, buffer: float,
             origin: Sequence[float] | None, report: _Reporter) -> tuple[TileGrid | None, dict, _Stats]:
    grid = None if origin is None else TileGrid(size, origin)
    schema, meta, stats = None, {}, _Stats()
    try:
        for chunk in chunks:
            source = metadata(chunk).get("source")
            _check_schema(chunk, schema, source)
            if schema is None:
                schema, meta = chunk.schema.remove_metadata(), metadata(chunk)
                spill.schema = schema.append(pa.field("point_index", pa.int64())).append(pa.field("core", pa.uint8()))
            # Without the metadata: a slice of a table keeps the whole table's "points" count.
            chunk = validate(chunk.replace_schema_metadata(None), source)
            if chunk.num_rows == 0:
                continue
            if grid is None:
                grid = TileGrid.anchored(size, chunk.column("x").to_numpy().min(), chunk.column("y").to_numpy().min())
            pieces, rows = _split_chunk(chunk, grid, buffer, stats.points)
            spill.add(pieces, rows)
            stats.add(chunk)
            report.advance(chunk.num_rows)
    finally:
        report.close()
    meta.pop("points", None)
    return grid, meta, stats


def tile_stream(chunks: Iterable[pa.Table], out_dir: str | Path, size: float, buffer: float,
                origin: Sequence[float] | None = None, flush_points: int = DEFAULT_FLUSH_POINTS, *,
                total_points: int | None = None, progress: Progress | bool | None = None) -> dict:
    """Tile a cloud given as canonical chunks (in source order) into `out_dir`; return the manifest.

    `size`: tile side in the cloud's unit; `buffer`: margin kept around each core square (the
    largest neighbourhood radius that will be used); `origin`: grid anchor (x, y), by default
    the first chunk's minimum x/y floored to a multiple of `size`. At most `flush_points` rows
    wait in memory before going to part files, so peak memory is about one chunk plus
    `flush_points` rows plus the largest tile. `progress`: True for tqdm bars, or a callback
    ``progress(stage, done, total)`` with stage "points" then "tiles".

    Tiles with no core point are not written. Any old manifest is removed first and the new one
    is written only after every tile, so a failure leaves no manifest, no temp files, and none of
    this run's tiles.
    """
    if not buffer >= 0 or not math.isfinite(buffer):
        raise ValueError(f"tile buffer must be a non-negative number, got {buffer!r}")
    if flush_points < 1:
        raise ValueError(f"flush_points must be at least 1, got {flush_points!r}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / MANIFEST).unlink(missing_ok=True)
    TileGrid(size, (0.0, 0.0) if origin is None else origin)  # checks size before reading a chunk
    scratch = Path(tempfile.mkdtemp(prefix=".tiling-", dir=out_dir))
    try:
        spill = _Spill(scratch, flush_points)
        grid, meta, stats = _consume(chunks, spill, size, buffer, origin,
                                     _Reporter(progress, "points", total_points))
        if stats.points == 0:
            raise CloudFormatError(meta.get("source"), "the cloud has no points: nothing to tile")
        tiles = _assemble(spill, out_dir, grid, float(buffer), meta, progress)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    manifest = _manifest(grid, float(buffer), meta, stats, spill, tiles)
    write_json(out_dir / MANIFEST, manifest, indent=1)
    _remove_stale(out_dir, {t["file"] for t in tiles})
    return manifest


def _assemble(spill: _Spill, out_dir: Path, grid: TileGrid, buffer: float, meta: dict,
              progress: Progress | bool | None) -> list[dict]:
    """Write each tile with a core point; on failure remove the ones this call wrote."""
    spill.flush()
    report = _Reporter(progress, "tiles", len(spill.index))
    entries: list[dict] = []
    try:
        with contextlib.closing(spill.tiles()) as tiles:
            for key, table in tiles:
                report.advance(1)
                entry = _write_tile(key, table, out_dir, grid, buffer, meta)
                if entry is not None:
                    entries.append(entry)
    except BaseException:
        for entry in entries:
            (out_dir / entry["file"]).unlink(missing_ok=True)
        raise
    finally:
        report.close()
    return entries


def _write_tile(key: int, table: pa.Table, out_dir: Path, grid: TileGrid, buffer: float,
                meta: dict) -> dict | None:
    """Write one tile (None, and nothing written, when it has no core point)."""
    core_points = int(np.count_nonzero(table.column("core").to_numpy()))
    if core_points == 0:
        return None
    ix, iy = _unkey(key)
    info = {"id": grid.tile_id(ix, iy), "index": [ix, iy], "bounds": grid.bounds(ix, iy),
            "size": grid.size, "buffer": buffer, "origin": list(grid.origin)}
    entry = {**info, "file": f"{info['id']}.parquet", "core_points": core_points, "points": table.num_rows}
    write_parquet(with_metadata(table, {**meta, "tile": info}), out_dir / entry["file"])
    return entry


def _manifest(grid: TileGrid, buffer: float, meta: dict, stats: _Stats, spill: _Spill,
              tiles: list[dict]) -> dict:
    keep = ("id", "index", "file", "core_points", "points", "bounds")
    return {
        "format": "pcss-tiles", "version": 1,
        "size": grid.size, "buffer": buffer, "origin": list(grid.origin),
        "points": stats.points, "bounds": stats.bounds(),
        "columns": list(spill.schema.names[:-len(RESERVED)]),
        "metadata": meta,
        "spill": {"flush_points": spill.flush_points, "part_files": len(spill.parts),
                  "max_buffered_rows": spill.max_pending_rows},
        "tiles": [{k: t[k] for k in keep} for t in tiles],
    }


def _remove_stale(out_dir: Path, current: set[str]) -> None:
    """Drop tile files of an earlier run that this one did not write (out_dir is tiling's own)."""
    for path in out_dir.iterdir():
        if _TILE_FILE.match(path.name) and path.name not in current:
            path.unlink(missing_ok=True)


def tile_file(path: str | Path, out_dir: str | Path, size: float, buffer: float, *,
              origin: Sequence[float] | None = None, chunk_points: int = 1_000_000,
              format: str | None = None, flush_points: int = DEFAULT_FLUSH_POINTS,
              total_points: int | None = None, progress: Progress | bool | None = None,
              **spec: Any) -> dict:
    """Tile a point cloud file by streaming it with ``pcss.io.iter_chunks``; return the manifest."""
    from pcss.io import iter_chunks

    chunks = iter_chunks(path, format, chunk_points, **spec)
    return tile_stream(chunks, out_dir, size, buffer, origin, flush_points,
                       total_points=total_points, progress=progress)


# --- reading back -------------------------------------------------------------------------------


def stitch(tiles: Iterable[str | Path | pa.Table]) -> pa.Table:
    """The original cloud from its tiles: core rows only, in point_index order, without the
    tiling columns; metadata of the source (the first tile's, less its "tile" entry).

    Raises CloudFormatError when the cores overlap or leave gaps (a tile missing or repeated).
    """
    cores, meta = [], None
    for tile in tiles:
        table = tile if isinstance(tile, pa.Table) else read_parquet(tile)
        if not set(RESERVED) <= set(table.column_names):
            raise CloudFormatError(None if isinstance(tile, pa.Table) else tile,
                                   f"not a tile written by pcss tiling (no {list(RESERVED)} columns)")
        if meta is None:
            meta = {k: v for k, v in metadata(table).items() if k != "tile"}
        cores.append(table.filter(pa.array(core_mask(table))).replace_schema_metadata(None))
    if not cores:
        raise ValueError("stitch needs at least one tile")
    joined = pa.concat_tables(cores)
    index = joined.column("point_index").to_numpy()
    order = np.argsort(index, kind="stable")
    if not np.array_equal(index[order], np.arange(index.size)):
        raise CloudFormatError(None, "tile cores do not cover points 0..n-1 exactly once "
                                     "(a tile is missing or given twice)")
    return with_metadata(joined.take(pa.array(order)).drop_columns(list(RESERVED)), meta)
