"""X, y for one scale, from feature tables and their cloud tiles, as Chapter 2 builds them.

Chapter 2's feature space (section 2.4.1, Table 2.2): "13 geometric features were calculated
in each support" and "Feature space was prepared for each point with the calculated geometric
features and z coordinate values". Table 2.2 has exactly 13 rows, and one of them is "Height
value Z_i", the z coordinate: so the 13 columns of a scale are the 12 neighbourhood features
at that radius plus ``height`` (z, which has no scale). ``height_difference`` (eq. 4.13) is a
Chapter 4 feature and is not in Table 2.2. ``CHAPTER2_FEATURES`` holds the list; config may
override it (``features:``).

Which points count:

- only core points of each tile (``core`` == 1; tiles without the column count all points),
  so that the buffer points shared by neighbouring tiles are counted once;
- points of the ignore class are dropped ("points labeled as 'undefined' were eliminated");
- points with any undefined (NaN) feature at that scale are dropped ("Points that did not have
  sufficient neighbor points for geometric properties were eliminated", section 2.5).

Every drop is counted by reason and returned, for the metrics JSON.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import pyarrow as pa

from pcss.errors import ConfigError

CHAPTER2_FEATURES: tuple[str, ...] = (
    "sum_of_eigenvalues", "omnivariance", "eigenentropy", "anisotropy", "planarity", "linearity",
    "surface_variation", "sphericity", "verticality", "height", "roughness",
    "normal_change_rate", "volume_density",
)
IGNORE = -1


def scale_name(scale: Any) -> str:
    """``1``, ``1.0``, ``"1"``, ``"r1"`` -> ``"r1"``; ``"k100"`` / ``"m30"`` pass through."""
    from pcss.features.neighbourhoods import format_number

    text = str(scale).strip()
    if text[:1] in "rkm" and text[1:2].isdigit():
        return text[0] + (format_number(float(text[1:])) if text[0] == "r" else text[1:])
    try:
        return "r" + format_number(float(text))
    except ValueError:
        raise ConfigError(f"cannot read scale {scale!r}: expected a radius (1.5) or a column "
                          "suffix (r1.5, k100, m30)") from None


def scale_columns(scale: Any, features: Sequence[str] | None = None) -> list[str]:
    """Feature columns of one scale, in ``features`` order (default ``CHAPTER2_FEATURES``):
    neighbourhood features get the ``_{scale}`` suffix, point features (height) none."""
    from pcss.features import registry

    suffix = scale_name(scale)
    try:
        names = registry.resolve(list(features) if features is not None else list(CHAPTER2_FEATURES))
    except ValueError as exc:
        raise ConfigError(f"features: {exc}") from None
    return [n if registry.BY_NAME[n].kind == "point" else f"{n}_{suffix}" for n in names]


@dataclass
class PointSet:
    """X (float32, n x d), y (int64), the columns of X, and the counts of what was dropped."""

    X: np.ndarray
    y: np.ndarray
    columns: list[str]
    dropped: dict[str, int] = field(default_factory=dict)
    xyz: np.ndarray | None = None     # float64 (n, 3), when asked for (figures)
    # Position of each point among all core points of the tiles (tile order): predictions of
    # different supports, each with its own dropped points, line up on it (figures).
    index: np.ndarray | None = None   # int64 (n,)
    core_points: int | None = None    # how many core points the tiles hold in all

    def __len__(self) -> int:
        return int(self.y.shape[0])


def _read(table: pa.Table | str | Path, columns: list[str] | None = None) -> pa.Table:
    if isinstance(table, pa.Table):
        return table
    import pyarrow.parquet as pq

    if columns is not None:   # read only what is needed: a feature table holds every scale
        present = set(pq.read_schema(table).names)
        columns = [c for c in columns if c in present]
    return pq.read_table(table, columns=columns)


def _height(tile: pa.Table) -> np.ndarray:
    """z in the tile's frame plus its z offset: the registry's ``height`` (for feature tables
    computed without it)."""
    from pcss.io import canonical

    offset = (canonical.metadata(tile).get("offset") or [0.0, 0.0, 0.0])[2]
    return (tile.column("z").to_numpy() + float(offset)).astype(np.float32)


def _tile_points(features, tile, columns: list[str], ignore: int, with_xyz: bool, where: str):
    ftab = _read(features, columns)
    tab = _read(tile, ["x", "y", "z", "class", "core"])
    if ftab.num_rows != tab.num_rows:
        raise ValueError(f"{where}: feature table has {ftab.num_rows} rows, its tile {tab.num_rows}")
    if "class" not in tab.column_names:
        raise ValueError(f"{where}: the cloud tile has no 'class' column")
    core = tab.column("core").to_numpy().astype(bool) if "core" in tab.column_names \
        else np.ones(tab.num_rows, bool)
    y = tab.column("class").to_numpy().astype(np.int64)
    labelled = core & (y != ignore)
    rows = np.flatnonzero(labelled)   # gather only these: a tile's buffer and ignored points never cost memory
    X = np.empty((rows.size, len(columns)), np.float32)
    for j, col in enumerate(columns):
        if col in ftab.column_names:
            X[:, j] = ftab.column(col).to_numpy(zero_copy_only=False)[rows]
        elif col == "height":
            X[:, j] = _height(tab)[rows]
        else:
            raise ValueError(f"{where}: feature table has no column {col!r} "
                             f"(has {ftab.column_names[:8]}...)")
    defined = np.isfinite(X).all(axis=1)
    counts = {"non_core": int((~core).sum()), "ignored": int((core & (y == ignore)).sum()),
              "undefined_features": int((~defined).sum())}
    keep = rows[defined]
    xyz = np.column_stack([tab.column(c).to_numpy()[keep] for c in "xyz"]) if with_xyz else None
    core_index = (np.cumsum(core) - 1)[keep]
    return X[defined], y[keep], counts, xyz, core_index, int(core.sum())


def point_set(features: Iterable, tiles: Iterable, scale: Any,
              feature_names: Sequence[str] | None = None, *, ignore: int = IGNORE,
              with_xyz: bool = False) -> PointSet:
    """Labelled, fully defined core points of one scale from row-aligned (feature table,
    cloud tile) pairs (``pa.Table`` or Parquet paths), concatenated in tile order."""
    columns = scale_columns(scale, feature_names)
    features, tiles = list(features), list(tiles)
    if len(features) != len(tiles) or not tiles:
        raise ValueError(f"need one feature table per tile: {len(features)} tables, {len(tiles)} tiles")
    Xs, ys, xyzs, indices = [], [], [], []
    dropped = {"non_core": 0, "ignored": 0, "undefined_features": 0}
    n_core = 0
    for i, (f, t) in enumerate(zip(features, tiles)):
        where = f"tile {i}" if isinstance(t, pa.Table) else str(t)
        X, y, counts, xyz, core_index, tile_core = _tile_points(f, t, columns, ignore, with_xyz, where)
        Xs.append(X)
        ys.append(y)
        xyzs.append(xyz)
        indices.append(core_index + n_core)
        n_core += tile_core
        for k, v in counts.items():
            dropped[k] += v
    return PointSet(np.concatenate(Xs), np.concatenate(ys), columns, dropped,
                    np.concatenate(xyzs) if with_xyz else None,
                    np.concatenate(indices).astype(np.int64), n_core)


def sample(points: PointSet, size: int | None, seed: int) -> PointSet:
    """A seeded random sample of ``size`` points without replacement (all if fewer or None);
    the points left out are counted as ``dropped["not_sampled"]``."""
    n = len(points)
    if size is None or size >= n:
        return PointSet(points.X, points.y, points.columns, {**points.dropped, "not_sampled": 0},
                        points.xyz, points.index, points.core_points)
    if size <= 0:
        raise ConfigError(f"training sample size must be positive, got {size}")
    idx = np.sort(np.random.default_rng(seed).choice(n, size=int(size), replace=False))
    return PointSet(points.X[idx], points.y[idx], points.columns,
                    {**points.dropped, "not_sampled": n - int(size)},
                    None if points.xyz is None else points.xyz[idx],
                    None if points.index is None else points.index[idx], points.core_points)
