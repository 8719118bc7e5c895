"""Public entry points: ``compute_features`` (arrays) and ``feature_table`` (pyarrow).

Flow: sort the points into a column grid once, centred (the cloud's minimum subtracted in
float64), then for chunks of query points compute primitives with one neighbour search per
point (all scales at once) and write the float32 features of each chunk straight into the
output. Memory is the output (4 bytes per value) plus about 70 bytes per point, and
the primitives of one chunk.
"""

from __future__ import annotations

import contextlib
import math
from typing import Iterator

import numba
import numpy as np
import pyarrow as pa

from pcss.features import kernels, registry
from pcss.features.columns import column, count_column, spec_columns
from pcss.features.neighbourhoods import Neighbourhood

CHUNK = 1 << 15   # query points per chunk of primitives (5 scales: 17 MB of float64; see BATCH)


@contextlib.contextmanager
def _threads(threads: int | None):
    """Run numba's parallel loops on ``threads`` threads (default: numba's setting)."""
    old = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(old)


@contextlib.contextmanager
def _dynamic(chunk: int):
    """Dynamic scheduling, ``chunk`` iterations at a time, for the loops inside (the kernels'
    blocks of query points cost more where the cloud is denser). Elsewhere static: dynamic
    scheduling of cheap iterations costs more than it balances."""
    old = numba.set_parallel_chunksize(chunk)
    try:
        yield
    finally:
        numba.set_parallel_chunksize(old)


def column_names(spec: Neighbourhood | str, features=None) -> list[str]:
    """Output columns in order: point features, then per scale its count and its features."""
    return spec_columns(spec, features)


def _check_xyz(xyz) -> np.ndarray:
    xyz = np.asarray(xyz, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise ValueError(f"xyz must have shape (N, 3), got {xyz.shape}")
    if xyz.shape[0] == 0:
        raise ValueError("xyz holds no points")
    if not np.all(np.isfinite(xyz)):
        raise ValueError(f"{int(np.count_nonzero(~np.isfinite(xyz).all(1)))} point(s) have "
                         "NaN or infinite coordinates")
    return xyz


def _query_indices(query_mask, n: int) -> np.ndarray:
    if query_mask is None:
        return np.arange(n, dtype=np.int64)
    mask = np.asarray(query_mask)
    if mask.dtype != bool or mask.shape != (n,):
        raise ValueError(f"query_mask must be a boolean array of shape ({n},), "
                         f"got {mask.dtype} {mask.shape}")
    return np.flatnonzero(mask)


def search_plan(c: np.ndarray, spec: Neighbourhood) -> tuple[float, bool]:
    """Grid column width and accumulation mode for a search (tuned on 2 cores, see benchmark).

    Columns are half the distance the search reaches (for kNN: about the k-th distance, from
    the density), but no more than about 2 per point. ``direct`` (accumulate straight from
    the columns' z-slices) pays where a point has hundreds of neighbours; sparser clouds
    gather the neighbours row by row into a buffer first.
    """
    return _plan(c[:: max(1, c.shape[0] // 100_000)], c.shape[0], c.max(axis=0), spec)


def _plan(sample: np.ndarray, n: int, top: np.ndarray, spec: Neighbourhood) -> tuple[float, bool]:
    """``search_plan`` from every k-th centred point (k = max(1, n // 100,000)), the number of
    points n and the centred maximum ``top``."""
    d = spec.distance
    per_area = _points_per_area(sample, n, d)
    expected = per_area * math.pi * d * d      # neighbours of a point on a surface
    if spec.kind == "knn" and per_area > 0:
        d = min(d, math.sqrt(spec.count / (math.pi * per_area)))
    smallest = math.sqrt(float(top[0] + 1e-9) * float(top[1] + 1e-9) / (2.0 * n))
    return max(0.5 * d, smallest, 1e-6), spec.kind == "radius" and expected > 300


def _points_per_area(sample: np.ndarray, n: int, cell: float) -> float:
    """Points per m² in x, y around a typical point (point-weighted) of a cloud of n points,
    from a sample of its centred points."""
    ix = np.floor(sample[:, 0] / cell).astype(np.int64)
    iy = np.floor(sample[:, 1] / cell).astype(np.int64)
    counts = np.unique(iy * (int(ix.max()) + 1) + ix, return_counts=True)[1].astype(np.float64)
    scale = n / sample.shape[0]
    return float((counts ** 2).sum() / counts.sum()) * scale / (cell * cell)


def _columns_table(spec: Neighbourhood, nbhd: list[str], first_row: int):
    """cols[s, f]: output row of NEIGHBOURHOOD[f] at scale s (-1 if not wanted)."""
    order = [f.name for f in registry.NEIGHBOURHOOD]
    cols = np.full((len(spec.scales), len(order)), -1, np.int64)
    row = first_row
    for s in range(len(spec.scales)):
        for name in nbhd:
            cols[s, order.index(name)] = row
            row += 1
    return cols


def _extremes(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``xyz.min(axis=0)``, ``xyz.max(axis=0)`` of an (N, 3) array, column by column (an axis-0
    reduction over rows of three is 5x slower: 23 against 4.5 ms for 990,000 points). The same
    values: a nonzero extreme has one bit pattern; a zero one, whose sign depends on the
    order of the reduction (-0.0 against 0.0), comes from the axis-0 reduction itself."""
    lo = np.array([xyz[:, k].min() for k in range(3)])
    hi = np.array([xyz[:, k].max() for k in range(3)])
    return (lo if lo.all() else xyz.min(axis=0)), (hi if hi.all() else xyz.max(axis=0))


class _Search:
    """The sorted grid of one cloud, ready for the kernels (coordinates centred at the min)."""

    def __init__(self, xyz: np.ndarray, spec: Neighbourhood, sensor_origin):
        self.spec = spec
        xyz = np.ascontiguousarray(xyz)
        self.shift, highest = _extremes(xyz)
        n, step = xyz.shape[0], max(1, xyz.shape[0] // 100_000)
        top = highest - self.shift   # (xyz - shift).max(axis=0): rounding is monotonic
        self.h, self.direct = _plan(xyz[::step] - self.shift, n, top, spec)
        self.order, self.xs, self.ys, self.zs, self.start, self.nx, self.ny = \
            kernels.build_grid(xyz, self.shift, self.h, top)
        self.span = float(np.linalg.norm(top)) + self.h
        self.origin = np.asarray(sensor_origin, np.float64) - self.shift
        self.radii = np.asarray(spec.radii, np.float64)

    def primitives(self, qpos: np.ndarray, rough: bool, zrange: bool, out: np.ndarray) -> None:
        """Primitives of the sorted points ``qpos`` into out (len(qpos), scales, NP)."""
        grid = (self.xs, self.ys, self.zs, self.start, self.nx, self.ny, self.h)
        with _dynamic(16):
            self._kernel(grid, qpos, rough, zrange, out)

    def _kernel(self, grid, qpos, rough, zrange, out):
        if self.spec.kind == "radius":
            kernels.radius_primitives(*grid, self.radii, qpos, self.origin, rough, zrange,
                                      self.direct, out)
        else:
            k = self.spec.count if self.spec.kind == "knn" else 0
            m = self.spec.count if self.spec.kind == "min" else 0
            kernels.nearest_primitives(*grid, self.radii[0], k, m, self.span, qpos, self.origin,
                                       rough, zrange, out)


def _neighbourhood_features(xyz, spec, nbhd, qidx, sensor_origin, progress=None):
    """Counts (S, nq) int32 and features (len(nbhd) * S, nq) float32, in query order."""
    search = _Search(xyz, spec, sensor_origin)
    if qidx.size == search.order.size:   # every point: the grid order itself
        qpos, perm = np.arange(qidx.size), search.order
    else:
        qpos, perm = _query_order(_inverse(search.order)[qidx])
    search.order = None
    rows = np.empty((_rows(spec, nbhd), qpos.size), np.int32)
    return _features_into(search, nbhd, qpos, perm, rows, _primitives(spec, qpos.size), progress)


def _primitives(spec: Neighbourhood, n: int) -> np.ndarray:
    """The buffer of one chunk's primitives (CHUNK or fewer query points)."""
    return np.empty((min(CHUNK, n), len(spec.scales), kernels.NP))


def _rows(spec: Neighbourhood, nbhd: list[str]) -> int:
    """Rows of a spec's output: its counts, then its features (per scale)."""
    return len(spec.scales) * (1 + len(nbhd))


def _features_into(search: _Search, nbhd, qpos, perm, rows, prim, progress):
    """Counts and features of the sorted query positions ``qpos`` into ``rows`` (int32, C
    order: the counts, then the features' float32 bits), moved to the query order ``perm``;
    ``prim``: the buffer of a chunk's primitives (``_primitives``). Returns the views (counts
    (S, nq) int32, features (len(nbhd) * S, nq) float32)."""
    nq, ns = qpos.size, len(search.spec.scales)
    counts, feats = rows[:ns], rows[ns:].view(np.float32)
    cols = _columns_table(search.spec, nbhd, 0)
    rough, zrange = "roughness" in nbhd, "height_difference" in nbhd
    for t0 in range(0, nq, CHUNK):
        part = qpos[t0:t0 + CHUNK]
        P = prim[: part.size]
        search.primitives(part, rough, zrange, P)
        registry.evaluate(P, cols, registry.MIN_NEIGHBOURS, feats, t0, counts)
        if progress is not None:
            progress(part.size)
    kernels.unpermute_rows(rows, perm, numba.get_num_threads())   # spatial -> input order
    return counts, feats


def _inverse(order: np.ndarray) -> np.ndarray:
    """For each input index, its position in the grid's order."""
    inverse = np.empty_like(order)
    inverse[order] = np.arange(order.size)
    return inverse


def _query_order(qsorted: np.ndarray):
    """From the grid positions of the query points (``inverse[qidx]``): those positions
    ascending (spatial order), and for each the output column it belongs to (its rank among
    the queries)."""
    perm = np.argsort(qsorted, kind="stable")
    return qsorted[perm], perm


def _point_feature(name, xyz, qidx, inputs):
    feat = registry.BY_NAME[name]
    if name == "height":
        return feat.fn(xyz[qidx, 2], inputs["offset"][2])
    if name == "range":
        return feat.fn(xyz[qidx], inputs["sensor_origin"])
    if name == "height_above_ground":
        if inputs["ground"] is None:
            raise ValueError("feature 'height_above_ground' needs the cloud's ground model "
                             "(ground=pcss.features.ground.fit_ground(...))")
        return feat.fn(xyz[qidx] + inputs["offset"], inputs["ground"])
    if name == "intensity":
        if inputs["intensity"] is None:
            raise ValueError("feature 'intensity' needs the intensity values (intensity=...)")
        values = np.asarray(inputs["intensity"])
        if values.shape != (xyz.shape[0],):
            raise ValueError(f"intensity must have shape ({xyz.shape[0]},), got {values.shape}")
        return feat.fn(values[qidx])
    raise AssertionError(f"no inputs wired for point feature {name!r}")


def point_features(xyz: np.ndarray, features, query_index=None, *,
                   sensor_origin=(0.0, 0.0, 0.0), intensity=None, offset=(0.0, 0.0, 0.0),
                   ground=None) -> dict[str, np.ndarray]:
    """The point features (no neighbourhood) among ``features``, inputs as in
    ``compute_features``; ``query_index``: only these points (default all)."""
    qidx = np.arange(len(xyz)) if query_index is None else query_index
    inputs = {"sensor_origin": sensor_origin, "intensity": intensity, "ground": ground,
              "offset": np.asarray(offset, np.float64).reshape(3)}
    return {n: _point_feature(n, xyz, qidx, inputs) for n in registry.resolve(features)
            if registry.BY_NAME[n].kind == "point"}


def compute_features(xyz: np.ndarray, spec: Neighbourhood | str, features=None,
                     query_mask=None, threads: int | None = None, *,
                     sensor_origin=(0.0, 0.0, 0.0), intensity=None,
                     offset=(0.0, 0.0, 0.0), ground=None,
                     progress=None) -> dict[str, np.ndarray]:
    """Per-point features of ``xyz`` (N, 3) in the neighbourhood ``spec`` (or its string).

    ``features``: registry names (default ``registry.GEOMETRIC``). ``query_mask``: compute
    only for these points (all points still serve as neighbours); the arrays then have one
    value per masked point, in input order. ``threads``: numba threads (default: numba's).
    ``sensor_origin`` (range, normal_angle) is in the frame of ``xyz``; ``offset`` takes that
    frame to the original coordinates (its z is added for ``height``); ``ground`` is the
    cloud's ``GroundModel`` (original coordinates) for ``height_above_ground``. ``progress``: called with the number of query points finished after
    each chunk (e.g. a tqdm bar's ``update``). Returns float32 arrays ``{feature}_{scale}`` /
    ``{feature}``, and int32 ``neighbours_{scale}``, in the order of ``column_names``.
    """
    spec = Neighbourhood.parse(spec)
    names = registry.resolve(features)
    xyz = _check_xyz(xyz)
    qidx = _query_indices(query_mask, xyz.shape[0])
    out = point_features(xyz, names, qidx, sensor_origin=sensor_origin, intensity=intensity,
                         offset=offset, ground=ground)
    nbhd = _neighbourhood_names(names)
    with _threads(threads):
        counts, feats = _neighbourhood_features(xyz, spec, nbhd, qidx, sensor_origin, progress)
    _add_columns(out, spec, nbhd, counts, feats)
    return out


def _neighbourhood_names(names: list[str]) -> list[str]:
    return [n for n in names if registry.BY_NAME[n].kind == "neighbourhood"]


def _add_columns(out: dict, spec: Neighbourhood, nbhd: list[str], counts, feats) -> None:
    """Name a spec's count and feature rows into ``out`` (the order of ``column_names``)."""
    row = 0
    for s, scale in enumerate(spec.scales):
        out[count_column(scale)] = counts[s]
        for name in nbhd:
            out[column(name, scale)] = feats[row]
            row += 1


# Rows of a batch in feature_batches (50 int32 / float32 columns: 26 MB). Fresh memory is slow
# to come by on the benchmark's machine: pcss features with 2^15-point chunks and 2^17-row
# batches against 2^16 / 2^18, 6 alternating runs: wall 3.76 s against 4.16 s (median), system
# CPU 0.26 s against 0.55 s, peak 300 MB against 346 MB.
BATCH = 1 << 17


def feature_batches(xyz: np.ndarray, specs, features=None, threads: int | None = None, *,
                    rows: int = BATCH, sensor_origin=(0.0, 0.0, 0.0), intensity=None,
                    offset=(0.0, 0.0, 0.0), ground=None,
                    progress=None) -> Iterator[dict[str, np.ndarray]]:
    """``compute_features`` for every point and each spec of ``specs`` in turn (columns merged as
    ``dict.update`` would: the point features once, then each spec's), given in batches of
    consecutive input rows: ``[0, rows)``, ``[rows, 2 rows)``... with the same values.

    Each spec's grid is built once; a batch's query points are sorted spatially as
    ``compute_features`` sorts a masked set. A batch's neighbourhood arrays live in buffers
    that the next batch reuses: write or copy them before asking for it. So a consumer that
    writes each batch out (``pcss features`` into Parquet) holds one batch of the output, not
    all of it. Checks (coordinates, features, inputs) fail before the first batch.
    """
    specs = [Neighbourhood.parse(s) for s in specs]
    names = registry.resolve(features)
    xyz = _check_xyz(xyz)
    inputs = dict(sensor_origin=sensor_origin, intensity=intensity, offset=offset, ground=ground)
    point_features(xyz, names, np.arange(0), **inputs)   # its errors now, on no point
    return _batches(xyz, specs, names, threads, max(1, int(rows)), inputs, progress)


def _batches(xyz, specs, names, threads, rows, inputs, progress):
    n, nbhd = xyz.shape[0], _neighbourhood_names(names)
    with _threads(threads):
        searches = [_Search(xyz, spec, inputs["sensor_origin"]) for spec in specs]
    buffers = [(np.empty(_rows(s.spec, nbhd) * min(rows, n), np.int32), _primitives(s.spec, rows))
               for s in searches]
    for lo in range(0, n, rows):
        hi = min(lo + rows, n)
        out = point_features(xyz, names, np.arange(lo, hi), **inputs)
        for search, (buffer, prim) in zip(searches, buffers):
            # the batch's grid positions, ascending, and the batch row of each: what
            # _query_order gives for these queries, without a sort
            qpos = np.flatnonzero((search.order >= lo) & (search.order < hi))
            perm = search.order[qpos] - lo
            block = buffer[: _rows(search.spec, nbhd) * (hi - lo)].reshape(-1, hi - lo)
            with _threads(threads):
                counts, feats = _features_into(search, nbhd, qpos, perm, block, prim, progress)
            _add_columns(out, search.spec, nbhd, counts, feats)
        yield out


def feature_table(table: pa.Table, spec: Neighbourhood | str, features=None,
                  threads: int | None = None, *, query_mask=None,
                  sensor_origin=(0.0, 0.0, 0.0), ground=None, progress=None) -> pa.Table:
    """The feature table of a canonical cloud tile: row-aligned, float32 features, counts.

    Rows follow ``table`` (or ``table.filter(query_mask)`` when a mask is given). ``height`` is
    z plus the tile's z offset (metadata ``offset``); ``intensity`` comes from its column;
    ``height_above_ground`` needs the cloud's ``ground`` model.
    The metadata (key ``pcss``) records the neighbourhood, the features and the source.
    """
    from pcss.io import canonical

    spec = Neighbourhood.parse(spec)
    names = registry.resolve(features)
    meta = canonical.metadata(table)
    xyz = np.column_stack([canonical.numpy_values(table.column(c)) for c in canonical.COORDINATES])
    intensity = (canonical.numpy_values(table.column("intensity"))
                 if "intensity" in table.column_names else None)
    offset = meta.get("offset") or [0.0, 0.0, 0.0]
    arrays = compute_features(xyz, spec, names, query_mask, threads, sensor_origin=sensor_origin,
                              intensity=intensity, offset=offset, ground=ground, progress=progress)
    out = pa.Table.from_arrays([canonical.arrow_array(v) for v in arrays.values()], names=list(arrays))
    info = {"neighbourhood": spec.to_dict(), "features": names,
            "columns": list(arrays), "covariance_divisor": "n",
            "source": {k: meta.get(k) for k in ("dataset", "source", "unit", "offset", "crs")},
            "source_points": table.num_rows, "sensor_origin": list(map(float, sensor_origin))}
    return canonical.with_metadata(out, info)


def compile_kernels() -> None:
    """Compile (or load from numba's cache) every kernel a feature table uses, on a tiny cloud:
    setup.sh calls it, so that the first ``pcss features`` or workflow job does not spend its
    first half minute compiling (several jobs at once would each compile the same kernels)."""
    rng = np.random.default_rng(0)
    xyz = rng.random((3000, 3)) * [20.0, 20.0, 5.0]
    names = [*registry.GEOMETRIC, *registry.RANGE_IMAGE]
    for spec in ("r0.5-1", "k10-d0.5", "m10-d0.5"):
        compute_features(xyz, spec, names, intensity=rng.random(len(xyz)).astype(np.float32), threads=1)
