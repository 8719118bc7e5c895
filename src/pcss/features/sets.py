"""Feature sets: a split's feature tables for one spec, paired with their tiles by a manifest;
and the completeness record that ties each feature table to the tile it was computed from.

The record is one field (``completeness``) of the table's pcss metadata, so it is written in the
same atomic write as the data (``pcss.io.parquet.write_feature_parquet``): a table that carries
it with ``complete: true`` was written whole. It names the tile (file name, row count and a
fingerprint of its points), the neighbourhood spec and the features. Every reader checks it
against the tile it is given (``check_record``): a table computed for another tile, for an
earlier version of the tile, or cut short is refused with a CloudFormatError naming both files
and saying to delete the table and rerun.

Why a record and not Snakemake's own bookkeeping: Snakemake checks its incomplete markers
(``.snakemake/incomplete/``) only for the jobs of the DAG it first builds; the per-tile feature
jobs exist only after the ``convert`` checkpoint is resolved, so a marker left for one of them
(a killed run) is never looked at, and the table is taken as done
(tests/workflow/test_incomplete_tiles.py shows it).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pcss.errors import CloudFormatError
from pcss.io import canonical
from pcss.io.atomic import write_json
from pcss.io.own_metadata import (boolean, checked_metadata, fields, integer, keyed, optional,
                                  parse_object, string, strings)
from pcss.io.tiles import tile_paths

RECORD = "completeness"
RECORD_VERSION = 1
# The tile columns the fingerprint covers: the coordinates and each point's index in the source.
FINGERPRINT_COLUMNS = ("x", "y", "z", "point_index")
REDO = ("delete the {what} and rerun (in the workflow, delete the part folder that holds it: "
        "the workflow recomputes the folder)")
# The record's shape (a table's metadata is read as untrusted input: pcss.io.own_metadata).
_RECORD_SHAPE = fields({"complete": boolean, "version": integer(1),
                        "tile": fields({"file": optional(string()), "rows": integer(0), "fingerprint": string()}),
                        "spec": string(), "features": strings(100_000), "columns": strings(100_000)})


def tile_fingerprint(tile: pa.Table) -> str:
    """blake2b (128 bits) of a tile's row count and the bytes of its coordinates and
    ``point_index`` (those it has): cheap next to reading the tile, and any other tile, or the
    same tile converted again from other points, gives another value."""
    digest = hashlib.blake2b(digest_size=16)
    digest.update(f"rows={tile.num_rows}".encode())
    for name in FINGERPRINT_COLUMNS:
        if name in tile.column_names:
            values = tile.column(name).to_numpy()
            digest.update(f";{name}:{values.dtype.kind}{values.dtype.itemsize}:".encode())
            digest.update(np.ascontiguousarray(values, dtype=values.dtype.newbyteorder("<")).data)
    return digest.hexdigest()


def completeness_record(tile: pa.Table, tile_file: str | Path | None, spec: str,
                        features: Sequence[str], columns: Sequence[str]) -> dict[str, Any]:
    """The record of a feature table computed from ``tile`` (``tile_file``: its path or name)."""
    return {"complete": True, "version": RECORD_VERSION,
            "tile": {"file": None if tile_file is None else Path(tile_file).name,
                     "rows": tile.num_rows, "fingerprint": tile_fingerprint(tile)},
            "spec": str(spec), "features": list(features), "columns": list(columns)}


def with_record(table: pa.Table, record: Mapping[str, Any]) -> pa.Table:
    """``table`` with ``record`` in its pcss metadata (the rest of the metadata kept)."""
    return canonical.with_metadata(table, {**canonical.metadata(table), RECORD: dict(record)})


def record_of(meta: Mapping[str, Any]) -> dict[str, Any] | None:
    """The completeness record in a table's pcss metadata, or None."""
    record = meta.get(RECORD)
    return record if isinstance(record, dict) else None


def check_record(features: str | Path | None, record: Mapping[str, Any] | None, tile: str | Path | None,
                 *, tile_rows: int, table_rows: int, fingerprint: str | None = None,
                 spec: str | None = None, what: str = "feature table") -> None:
    """CloudFormatError (naming the feature table and the tile) unless ``record`` says the
    table is complete and was computed from this tile: the tile's file name, its ``tile_rows``,
    the table's own ``table_rows``; its points (``fingerprint``) and the ``spec`` where given."""
    where = f"{what} of tile {tile if tile is not None else '<in-memory tile>'}: "

    def refuse(problem: str) -> None:
        raise CloudFormatError(features, f"{where}{problem}; {REDO.format(what=what)}")

    if record is None:
        refuse("it has no completeness record (it was written by a pcss from before feature tables "
               "carried one, or not by the workflow's features job), so nothing shows it is whole "
               "and belongs to this tile")
    problem = _RECORD_SHAPE(record)
    if problem:
        refuse(f"its completeness record is not one pcss writes ({keyed(RECORD, problem)})")
    if record.get("complete") is not True:
        refuse("its completeness record does not say complete: the job that wrote it did not finish")
    recorded = record.get("tile") or {}
    name = None if tile is None else Path(tile).name
    if name is not None and recorded.get("file") not in (None, name):
        refuse(f"it was computed for tile {recorded.get('file')}, not {name}")
    if recorded.get("rows") != tile_rows:
        refuse(f"it was computed for a tile of {recorded.get('rows')} rows; the tile has {tile_rows}")
    if table_rows != tile_rows:
        refuse(f"it has {table_rows} rows, the tile {tile_rows} (the table was cut short or altered)")
    if fingerprint is not None and recorded.get("fingerprint") != fingerprint:
        refuse("it was computed from other points than the tile holds now (the tile's fingerprint "
               "differs: the tile was converted again after the table was written)")
    if spec is not None and record.get("spec") != str(spec):
        refuse(f"it was computed for neighbourhood {record.get('spec')}, not {spec}")


def _footer(path: str | Path, what: str) -> pq.FileMetaData:
    try:
        return pq.ParquetFile(path).metadata
    except (pa.ArrowInvalid, OSError) as exc:
        raise CloudFormatError(path, f"not a readable {what} ({exc})") from exc


def _meta(footer: pq.FileMetaData, path: str | Path) -> dict[str, Any]:
    raw = (footer.metadata or {}).get(canonical.METADATA_KEY)
    return checked_metadata(raw, path) if raw else {}


def check_pair(features: str | Path, tile: str | Path, *, spec: str | None = None,
               points: bool = False) -> None:
    """Check a feature table file's record against its tile file: from the two files' footers
    only, and with ``points`` also the tile's fingerprint (which reads its coordinates)."""
    table = _footer(features, "feature table")
    tile_footer = _footer(tile, "cloud tile")
    fingerprint = None
    if points:
        present = set(tile_footer.schema.names)
        fingerprint = tile_fingerprint(pq.read_table(
            tile, columns=[c for c in FINGERPRINT_COLUMNS if c in present]))
    check_record(features, record_of(_meta(table, features)), tile, tile_rows=tile_footer.num_rows,
                 table_rows=table.num_rows, fingerprint=fingerprint, spec=spec)


def write_feature_manifest(tiles_dir: str | Path, feature_paths: Iterable[str | Path],
                           out: str | Path, spec: str | None = None) -> dict:
    """Pair each tile of `tiles_dir` with its feature table (same stem); check every table's
    completeness record against its tile, points included (``check_pair``); write the manifest.
    Any table that fails stops it, before anything is written: one error naming the first such
    table and counting the others."""
    by_stem = {Path(p).stem: str(p) for p in feature_paths}
    pairs, failed = [], []
    for tile in tile_paths(tiles_dir):
        if tile.stem not in by_stem:
            raise CloudFormatError(tile, "no feature table for this tile")
        try:
            check_pair(by_stem[tile.stem], tile, spec=spec, points=True)
        except CloudFormatError as exc:
            failed.append(exc)
        pairs.append({"tile": str(tile), "features": by_stem[tile.stem]})
    if failed:
        others = f" ({len(failed) - 1} more table(s) of this split fail too: " \
                 f"{', '.join(e.path or '' for e in failed[1:])})" if len(failed) > 1 else ""
        raise CloudFormatError(failed[0].path, failed[0].problem + others)
    manifest = {"tiles": pairs}
    write_json(out, manifest, indent=1)
    return manifest


def read_feature_manifest(path: str | Path) -> tuple[list[str], list[str]]:
    """(feature table paths, tile paths), row-aligned pairs in tile order. Each table's
    completeness record is checked against its tile from the files' footers (``check_pair``;
    the tile's points are checked by ``read_tile_points`` as it reads them)."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise CloudFormatError(path, f"not a readable feature manifest ({exc})") from exc
    doc = parse_object(raw, path, "feature manifest")   # bounded: a manifest is a file too
    try:
        pairs = doc["tiles"]
        features, tiles = [p["features"] for p in pairs], [p["tile"] for p in pairs]
    except (KeyError, TypeError) as exc:
        raise CloudFormatError(path, f"not a readable feature manifest ({exc!r})") from exc
    if not all(isinstance(p, str) for p in features + tiles):
        raise CloudFormatError(path, "not a readable feature manifest (a path that is not a string)")
    for feature_path, tile in zip(features, tiles):
        check_pair(feature_path, tile)
    return features, tiles
