"""Features of a cloud tile: computed for its core points, using the buffer as neighbours.

The result is row-aligned with the tile (same rows, same order). Buffer rows are not computed
(their own neighbourhoods are cut off by the tile's edge): their features are NaN and their
neighbour count is -1, which no computed point can have, so "undefined because too few
neighbours" (count ≥ 0, NaN) stays distinguishable from "not computed here".

Scans (tiles of tile mode ``frames``, one frame each) may hold no-return points: the sensor
wrote a point at exactly (0, 0, 0) where no echo came back (a RELLIS-3D Ouster frame: 53,364 of
131,072). They are not points of the scene, so they are left out of the queries and of the
neighbour search alike: their features are NaN and their neighbour count is
``NO_RETURN_COUNT`` (0: no neighbours, as no point is there); point features (height, range,
intensity) are NaN for them too. Without this each of them had all the others as neighbours
(the RELLIS-3D sample frame at m50-d0.5: 10.9 s; without them 1.2 s, 2 cores), and 4 of its
77,708 real points grew their neighbourhood out to them. The metadata counts them
(``no_return_points``).

The table carries its completeness record (``pcss.features.sets``: the tile it was computed
from, the spec, the features), which every reader checks against the tile it is paired with.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Iterable

import numpy as np
import pyarrow as pa

from pcss.errors import ConfigError
from pcss.features import registry
from pcss.features.columns import spec_columns
from pcss.features.compute import feature_table
from pcss.features.neighbourhoods import Neighbourhood
from pcss.features.sets import completeness_record, with_record
from pcss.io import canonical
from pcss.io.atomic import atomic_dir
from pcss.io.parquet import read_parquet, write_feature_parquet
from pcss.io.tiles import core_mask

NOT_COMPUTED = -1
NO_RETURN_COUNT = 0


def check_buffer(spec: Neighbourhood | str, buffer: float, where: str = "") -> None:
    """A tile buffer must hold every neighbour a core point can have."""
    spec = Neighbourhood.parse(spec)
    # For a min-count spec (m30-d0.5) the neighbourhood grows past d where d holds fewer than
    # m points; such growth at a tile edge can reach beyond the buffer: documented, not checked.
    reach = spec.distance
    if reach > buffer:
        raise ConfigError(f"{where}neighbourhood {spec} reaches {reach:g} m but the tiles' buffer is "
                          f"{buffer:g} m: results at tile edges would differ from the whole cloud's; "
                          f"raise tiling.buffer in the dataset's registry entry")


def tile_feature_table(tile: pa.Table, spec: Neighbourhood | str, features=None,
                       threads: int | None = None, progress=None, tile_file=None) -> pa.Table:
    """The feature table of one tile (see module docstring); ``progress`` as in
    ``compute_features`` (counts core points); ``tile_file``: the tile's path (or name), for
    the completeness record."""
    core = core_mask(tile)
    returns = ~no_returns(tile)
    if returns.all():
        computed = feature_table(tile, spec, features, threads, query_mask=core, progress=progress)
    elif returns.any():
        scene = canonical.with_metadata(tile.filter(pa.array(returns)), canonical.metadata(tile))
        computed = feature_table(scene, spec, features, threads,
                                 query_mask=core[returns], progress=progress)
    else:
        computed = _nothing_computed(tile, spec, features)
    if progress is not None and not returns.all():
        progress(int(np.count_nonzero(core & ~returns)))   # the no-returns count as done
    meta = canonical.metadata(computed)
    record = completeness_record(tile, tile_file, str(Neighbourhood.parse(spec)), meta.get("features") or [],
                                 computed.column_names)
    if core.all() and returns.all():
        return with_record(computed, record)
    meta = {**meta, "source_points": tile.num_rows}
    if not core.all():
        meta["not_computed_count"] = NOT_COMPUTED
    if not returns.all():
        meta.update(no_return_points=int(np.count_nonzero(~returns)), no_return_count=NO_RETURN_COUNT)
    columns = {}
    for name in computed.column_names:
        values = computed.column(name).to_numpy()
        integer = values.dtype.kind in "iu"
        full = np.full(tile.num_rows, NOT_COMPUTED if integer else np.nan, dtype=values.dtype)
        full[~returns] = NO_RETURN_COUNT if integer else np.nan
        full[core & returns] = values
        columns[name] = pa.array(full)
    return with_record(canonical.with_metadata(pa.table(columns), meta), record)


def write_feature_part(tile_files: Iterable[str | Path], out_dir: str | Path, spec: Neighbourhood | str,
                       features=None, threads: int | None = None,
                       progress: Callable[[int], None] | None = None,
                       on_table: Callable[[Path, pa.Table], None] | None = None) -> list[Path]:
    """The feature tables of a group of tiles (``pcss.io.tiles.tile_parts``): ``write_part``
    with ``tile_feature_table``."""
    return write_part(tile_files, out_dir, lambda tile, tile_file: tile_feature_table(
        tile, spec, features, threads=threads, progress=progress, tile_file=tile_file), on_table)


def write_part(tile_files: Iterable[str | Path], out_dir: str | Path,
               table_of: Callable[[pa.Table, Path], pa.Table],
               on_table: Callable[[Path, pa.Table], None] | None = None) -> list[Path]:
    """One per-tile table (``table_of(tile, tile_file)``) for each tile of a group, as
    ``<tile stem>.parquet`` in the folder ``out_dir``, which appears only once every table is
    written (``atomic_dir``: a job killed halfway leaves no folder to be taken as done). Tiles
    are read and computed one at a time. Returns the tables' final paths."""
    out_dir = Path(out_dir)
    written = []
    with atomic_dir(out_dir) as tmp:
        for tile_file in map(Path, tile_files):
            table = table_of(read_parquet(tile_file), tile_file)
            write_feature_parquet(table, tmp / f"{tile_file.stem}.parquet")
            written.append(out_dir / f"{tile_file.stem}.parquet")
            if on_table is not None:
                on_table(written[-1], table)
    return written


def no_returns(tile: pa.Table) -> np.ndarray:
    """bool per row: a no-return of a scan (module docstring), a point at exactly (0, 0, 0)
    of a tile of tile mode ``frames``; all False for other tiles."""
    if (canonical.metadata(tile).get("tile") or {}).get("mode") != "frames":
        return np.zeros(tile.num_rows, bool)
    zero = np.ones(tile.num_rows, bool)
    for axis in "xyz":
        zero &= tile.column(axis).to_numpy() == 0
    return zero


def _nothing_computed(tile: pa.Table, spec, features) -> pa.Table:
    """A frame of no-returns only: every column empty (filled in by the caller)."""
    names = registry.resolve(features)
    cols = spec_columns(spec, names)
    table = pa.table({c: pa.array(np.empty(0, np.int32 if c.startswith("neighbours_") else np.float32))
                      for c in cols})
    return canonical.with_metadata(table, {"neighbourhood": Neighbourhood.parse(spec).to_dict(),
                                           "features": names, "columns": cols, "source_points": tile.num_rows})
