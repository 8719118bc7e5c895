"""Files of the ranking stage: reading scoring inputs; writing scores JSON, subsets JSON and
per-subset input tables.

All writes are atomic (temp file, then rename), so a failed job never leaves a file a later
job would take as complete.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pcss.errors import CloudFormatError
from pcss.features.reader import read_tile_points
from pcss.io.atomic import atomic_path, write_json
from pcss.io.canonical import metadata, with_metadata
from pcss.results.ranking import read_scores, write_scores
from pcss.selection.config import SubsetsConfig
from pcss.selection.data import Scores
from pcss.selection.select import Selection
from pcss.selection.subsets import ResolvedSubset

log = logging.getLogger(__name__)


def read_scoring_inputs(feature_paths: Sequence[str | Path], cloud_paths: Sequence[str | Path],
                        columns: Sequence[str], label: str = "class") -> tuple[pa.Table, np.ndarray]:
    """The feature columns of the core points of several tiles stacked, and their classes
    (``pcss.features.reader``: each feature table row-aligned with its cloud tile)."""
    if len(feature_paths) != len(cloud_paths):
        raise CloudFormatError(None, f"{len(feature_paths)} feature tables but {len(cloud_paths)} cloud tiles")
    points = [read_tile_points(f, c, columns, label=label) for f, c in zip(feature_paths, cloud_paths)]
    if not points:
        raise CloudFormatError(None, "no tiles to score")
    return pa.concat_tables([p.table() for p in points]), np.concatenate([p.classes for p in points])


def scores_document(rankings: Mapping[str, Scores | Mapping[str, float]]) -> dict[str, dict[str, float]]:
    """method -> {feature -> score}: the body of a scores document (``pcss.results.ranking``)."""
    return {m: dict(r.scores if isinstance(r, Scores) else r) for m, r in rankings.items()}


def write_scores_json(path: str | Path, rankings: Mapping[str, Scores | Mapping[str, float]]) -> None:
    write_scores(path, scores_document(rankings))


def read_scores_json(path: str | Path) -> dict[str, dict[str, float]]:
    """Read a scores document back (method -> {feature -> score})."""
    return read_scores(path)


def subsets_document(config: SubsetsConfig, resolved: Mapping[str, ResolvedSubset],
                     selections: Mapping[str, Selection],
                     rankings: Mapping[str, Scores] | None = None,
                     notes: Sequence[str] = ()) -> dict[str, Any]:
    """The subsets JSON: each subset's column list, and the selections and counts behind it."""
    return {
        "dataset": config.dataset,
        "neighbourhood": config.neighbourhood,
        "config": config.source,
        "selection": {m: s.as_dict() for m, s in selections.items()},
        "scoring": {m: r.summary() for m, r in (rankings or {}).items() if isinstance(r, Scores)},
        "thesis_differences": list(notes),
        "subsets": {name: r.as_dict() for name, r in resolved.items()},
    }


def write_subsets_json(path: str | Path, config: SubsetsConfig, resolved: Mapping[str, ResolvedSubset],
                       selections: Mapping[str, Selection], rankings: Mapping[str, Scores] | None = None,
                       notes: Sequence[str] = ()) -> None:
    write_json(path, subsets_document(config, resolved, selections, rankings, notes), indent=1)


def _read(table_or_path: pa.Table | str | Path, columns: Sequence[str], what: str) -> tuple[pa.Table, Any]:
    if isinstance(table_or_path, pa.Table):
        source = metadata(table_or_path).get("source") or f"<{what} table>"
        table = table_or_path
    else:
        source = table_or_path
        try:
            schema = pq.read_schema(table_or_path)
        except (pa.ArrowInvalid, OSError) as exc:
            raise CloudFormatError(table_or_path, f"not a readable Parquet file ({exc})") from exc
        missing = [c for c in columns if c not in schema.names]
        if missing:
            raise CloudFormatError(table_or_path, f"{what} has no column(s) {missing} (has {schema.names})")
        table = pq.read_table(table_or_path, columns=list(columns))
    missing = [c for c in columns if c not in table.column_names]
    if missing:
        raise CloudFormatError(source, f"{what} has no column(s) {missing} (has {table.column_names})")
    return table, source


def subset_table(subset: ResolvedSubset | Sequence[str], cloud: pa.Table | str | Path,
                 features: pa.Table | str | Path | None, *, label: str = "class",
                 fill_undefined: float | None = None, keep: Sequence[str] = ()) -> pa.Table:
    """The per-point input of one subset: its columns from the cloud tile and the feature table,
    then `label`, row-aligned with both (no point is dropped; undefined features stay NaN unless
    `fill_undefined` is given), then those `keep` columns of the cloud that it has (e.g. a
    tile's ``core`` flag, so a reader can tell core points from buffer). The cloud's metadata
    (offset, class names) is kept, with the subset's name and columns added."""
    if not isinstance(subset, ResolvedSubset):
        subset = _split_columns(subset, features)
    wanted = [*subset.cloud_columns, label]
    extra = [c for c in keep if c not in wanted and c not in subset.feature_columns
             and c in _column_names(cloud)]
    cloud_table, cloud_src = _read(cloud, [*wanted, *extra], "cloud tile")
    parts = {c: cloud_table.column(c) for c in subset.cloud_columns}
    if subset.feature_columns:
        if features is None:
            raise CloudFormatError(cloud_src, f"subset {subset.name} needs a feature table")
        feat_table, feat_src = _read(features, subset.feature_columns, "feature table")
        if feat_table.num_rows != cloud_table.num_rows:
            raise CloudFormatError(feat_src, f"feature table has {feat_table.num_rows} rows, "
                                             f"cloud tile {cloud_src} has {cloud_table.num_rows}")
        for c in subset.feature_columns:
            parts[c] = _feature_column(feat_table.column(c), fill_undefined)
    parts[label] = cloud_table.column(label)
    for c in extra:
        parts[c] = cloud_table.column(c)
    table = pa.table(parts)
    meta = {**metadata(cloud_table), "subset": subset.name, "subset_columns": list(subset.columns),
            "undefined_points": _undefined(table, subset.feature_columns)}
    return with_metadata(table, meta)


def _column_names(table_or_path: pa.Table | str | Path) -> list[str]:
    if isinstance(table_or_path, pa.Table):
        return table_or_path.column_names
    try:
        return pq.read_schema(table_or_path).names
    except (pa.ArrowInvalid, OSError) as exc:
        raise CloudFormatError(table_or_path, f"not a readable Parquet file ({exc})") from exc


def _split_columns(columns: Sequence[str], features: Any) -> ResolvedSubset:
    """A plain column list: the feature table's columns come from it, the rest from the cloud."""
    if features is None:
        feature_names: set[str] = set()
    elif isinstance(features, pa.Table):
        feature_names = set(features.column_names)
    else:
        feature_names = set(pq.read_schema(features).names)
    cloud = tuple(c for c in columns if c not in feature_names)
    feats = tuple(c for c in columns if c in feature_names)
    return ResolvedSubset("custom", tuple(columns), cloud, feats)


def _feature_column(column: pa.ChunkedArray, fill: float | None) -> pa.Array:
    values = column.to_numpy(zero_copy_only=False).astype(np.float32, copy=False)
    if fill is not None:
        values = np.where(np.isfinite(values), values, np.float32(fill))
    return pa.array(values, type=pa.float32())


def _undefined(table: pa.Table, feature_columns: Sequence[str]) -> int:
    if not feature_columns:
        return 0
    stacked = np.column_stack([table.column(c).to_numpy() for c in feature_columns])
    return int((~np.isfinite(stacked)).any(axis=1).sum())


def materialise_subset(subset: ResolvedSubset | Sequence[str], cloud: pa.Table | str | Path,
                       features: pa.Table | str | Path | None, out: str | Path, *,
                       label: str = "class", fill_undefined: float | None = None,
                       keep: Sequence[str] = ()) -> pa.Table:
    """Write `subset_table(...)` to `out` (Parquet, atomically) and return it."""
    table = subset_table(subset, cloud, features, label=label, fill_undefined=fill_undefined, keep=keep)
    with atomic_path(out) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    log.info("%s: subset %s, %d points, columns %s", out, subset_name(subset), table.num_rows,
             table.column_names)
    return table


def subset_name(subset: ResolvedSubset | Sequence[str]) -> str:
    return subset.name if isinstance(subset, ResolvedSubset) else "custom"
