"""One scan as the networks see it: its bands projected to a range image, its label image,
and every point's pixel for the way back.

``make_frame`` reads a frame's cloud tile (``x, y, z, intensity, class`` and, for sensor grids,
``ring, column``; ``pcss.datasets.convert``) and its feature table (checked against the tile by
its completeness record, ``pcss.features.sets``), projects the points
(``pcss.range.projection``) and writes each band's winners into the image
(``pcss.range.bands``). A ``RangeFrame`` keeps the bands un-normalised (statistics and
normalisation are the training's choice), the winners' classes as the label image, and per
point its pixel, class, range and coordinates, so predictions go back to every point, hidden
ones included, and metrics are computed on points.

Saved as one ``.npz`` per frame (``save_frame``: written atomically; ``load_frame`` reads it
with ``allow_pickle=False``, so loading executes nothing, and names the file when it is not a
readable frame).
"""

from __future__ import annotations

import json
import warnings
import zipfile
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pcss.errors import CloudFormatError, ConfigError
from pcss.features.neighbourhoods import Neighbourhood
from pcss.features.sets import check_record, record_of, tile_fingerprint
from pcss.io import canonical
from pcss.io.atomic import atomic_path
from pcss.range.bands import POINT_BANDS, feature_columns, needs_features, point_bands, resolve_bands
from pcss.range.projection import PixelMap, projection_from_dict

FORMAT = "pcss-range-frame"
FORMAT_VERSION = 1
TILE_COLUMNS = ("x", "y", "z", "intensity", "class", "ring", "column", "point_index")
ARRAYS = ("bands", "labels", "winner", "rows", "cols", "point_class", "point_range", "xyz")


@dataclass
class RangeFrame:
    """One frame's range image (module docstring). Empty pixels: bands 0, labels -1."""

    bands: np.ndarray            # (C, H, W) float32, un-normalised; NaN where a feature is undefined
    band_names: tuple[str, ...]
    labels: np.ndarray           # (H, W) int16: the winners' class, -1 = empty or ignored
    winner: np.ndarray           # (H, W) int32: the point each pixel shows, -1 = empty
    rows: np.ndarray             # (n,) int32 per point, -1 = no pixel
    cols: np.ndarray             # (n,) int32
    point_class: np.ndarray      # (n,) int16, -1 = ignored
    point_range: np.ndarray      # (n,) float32, |xyz| (0 for no-returns)
    xyz: np.ndarray              # (n, 3) float32, the tile's coordinates
    projection: dict[str, Any]   # the projection's to_dict()
    frame: str                   # the tile's id
    class_names: tuple[str, ...] = ()

    @property
    def height(self) -> int:
        return int(self.labels.shape[0])

    @property
    def width(self) -> int:
        return int(self.labels.shape[1])

    @cached_property
    def pixel_map(self) -> PixelMap:
        return PixelMap(self.rows, self.cols, self.height, self.width, self.winner.astype(np.int64))

    @property
    def mask(self) -> np.ndarray:
        """(H, W) bool: the pixel shows a point."""
        return self.winner >= 0

    @property
    def range_image(self) -> np.ndarray:
        """(H, W) float32: the winners' range, -1 in empty pixels (as RangeNet++)."""
        return self.pixel_map.image(self.point_range, fill=-1.0)

    def band(self, name: str) -> np.ndarray:
        """(H, W) one band by name."""
        return self.bands[list(self.band_names).index(name)]


def _read(source, columns: Sequence[str] | None, what: str) -> tuple[pa.Table, str | None]:
    if isinstance(source, pa.Table):
        return source, None
    try:
        present = pq.read_schema(source).names
        wanted = present if columns is None else [c for c in columns if c in present]
        return pq.read_table(source, columns=wanted), str(source)
    except (pa.ArrowInvalid, OSError) as exc:
        raise CloudFormatError(source, f"not a readable {what} ({exc})") from exc


def _check_features(ftab: pa.Table, fname: str | None, tile: pa.Table, tname: str | None, spec) -> None:
    """The feature table belongs to the tile: its completeness record (``pcss.features.sets``);
    a table without one (in memory, or written by ``pcss features``) only by its length."""
    record = record_of(canonical.metadata(ftab))
    if record is None:
        if ftab.num_rows != tile.num_rows:
            raise CloudFormatError(fname, f"feature table has {ftab.num_rows} rows, its tile {tile.num_rows}"
                                          + (f" ({tname})" if tname else ""))
        if fname is not None:
            warnings.warn(f"{fname}: feature table without a completeness record: not checked against "
                          f"its tile {tname or '<in-memory tile>'}", stacklevel=3)
        return
    check_record(fname, record, tname, tile_rows=tile.num_rows, table_rows=ftab.num_rows,
                 fingerprint=tile_fingerprint(tile),
                 spec=None if spec is None else str(Neighbourhood.parse(spec)))


def _classes(tile: pa.Table, tname: str | None) -> np.ndarray:
    """int16 class per point, the tile's ignore id as -1 (no class column: all -1)."""
    if "class" not in tile.column_names:
        return np.full(tile.num_rows, -1, np.int16)
    cls = tile.column("class").to_numpy(zero_copy_only=False).astype(np.int64)
    ignore = canonical.metadata(tile).get("ignore_class", -1)
    cls = np.where((cls == ignore) | (cls < 0), -1, cls)
    if cls.size and cls.max() > np.iinfo(np.int16).max:
        raise CloudFormatError(tname, f"class ids up to {cls.max()} do not fit int16")
    return cls.astype(np.int16)


def make_frame(tile: str | Path | pa.Table, features: str | Path | pa.Table | None, projection,
               spec: str | Neighbourhood | None = None,
               band_names: str | Sequence[str] | None = None) -> RangeFrame:
    """The ``RangeFrame`` of one frame tile with its feature table (None: point bands only).

    ``projection``: a ``SphericalProjection`` / ``GridProjection`` or its ``to_dict()``;
    ``spec``: the feature table's neighbourhood (``m50-d0.5``), which names its columns and is
    checked against the table's record; ``band_names``: a band set or list (default: every
    band the inputs give: all of ``BANDS`` with features, the point bands without).
    """
    if isinstance(projection, Mapping):
        projection = projection_from_dict(projection)
    names = resolve_bands(band_names) if band_names is not None else \
        resolve_bands(None if features is not None else list(POINT_BANDS))
    tab, tname = _read(tile, TILE_COLUMNS, "cloud tile")
    ftab, fname = None, None
    if needs_features(names):
        if features is None:
            raise ConfigError(f"bands {[n for n in names if n not in POINT_BANDS]} need the frame's feature table")
        if spec is None:
            raise ConfigError("feature bands need the feature table's neighbourhood spec (e.g. m50-d0.5)")
        ftab, fname = _read(features, list(feature_columns(names, spec).values()), "feature table")
        _check_features(ftab, fname, tab, tname, spec)
    xyz = np.column_stack([tab.column(c).to_numpy() for c in "xyz"]).astype(np.float64)
    grid = [tab.column(c).to_numpy() if c in tab.column_names else None for c in ("ring", "column")]
    try:
        pm = projection.project(xyz, *grid)
    except ValueError as exc:
        raise CloudFormatError(tname, str(exc)) from None
    values = point_bands(tab, ftab, names, spec, tile_name=tname, features_name=fname)
    point_class = _classes(tab, tname)
    with np.errstate(invalid="ignore"):
        point_range = np.sqrt(np.einsum("ij,ij->i", xyz, xyz)).astype(np.float32)
    meta = canonical.metadata(tab)
    frame_id = (meta.get("tile") or {}).get("id") or (Path(tname).stem if tname else "frame")
    return RangeFrame(
        bands=pm.image(values, fill=0.0), band_names=tuple(names),
        labels=pm.image(point_class, fill=-1), winner=pm.winner.astype(np.int32),
        rows=pm.rows, cols=pm.cols, point_class=point_class, point_range=point_range,
        xyz=xyz.astype(np.float32), projection=projection.to_dict(), frame=str(frame_id),
        class_names=tuple(meta.get("class_names") or ()))


def save_frame(path: str | Path, frame: RangeFrame, compress: bool = True) -> Path:
    """Write ``frame`` to ``path`` (.npz) atomically: no pickled objects, metadata as JSON."""
    path = Path(path)
    meta = {"format": FORMAT, "version": FORMAT_VERSION, "band_names": list(frame.band_names),
            "projection": frame.projection, "frame": frame.frame, "class_names": list(frame.class_names)}
    arrays = {name: np.ascontiguousarray(getattr(frame, name)) for name in ARRAYS}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            (np.savez_compressed if compress else np.savez)(fh, meta=np.array(json.dumps(meta)), **arrays)
    return path


def _open(path: str | Path, names: Sequence[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The metadata and the arrays ``names`` of a saved frame (an .npz reads only those)."""
    path = Path(path)
    if not path.is_file():
        raise CloudFormatError(path, "range frame file does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"][()]))
            arrays = {name: data[name] for name in names}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise CloudFormatError(path, f"not a readable range frame ({type(exc).__name__}: {exc}); "
                                     "delete it and rerun the range_images job") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CloudFormatError(path, f"not a range frame (format {meta.get('format') if isinstance(meta, dict) else meta!r})")
    if meta.get("version") != FORMAT_VERSION:
        raise CloudFormatError(path, f"range frame version {meta.get('version')}, this pcss reads {FORMAT_VERSION}")
    return meta, arrays


def load_frame(path: str | Path) -> RangeFrame:
    """The frame saved at ``path``; CloudFormatError naming the file when it is not one."""
    meta, arrays = _open(path, ARRAYS)
    _check_shapes(Path(path), arrays, len(meta["band_names"]))
    return RangeFrame(band_names=tuple(meta["band_names"]), projection=meta["projection"],
                      frame=str(meta["frame"]), class_names=tuple(meta.get("class_names") or ()), **arrays)


@dataclass
class RangeImage:
    """The image part of a saved frame, what training reads (no per-point arrays)."""

    bands: np.ndarray
    band_names: tuple[str, ...]
    labels: np.ndarray
    winner: np.ndarray
    frame: str

    @property
    def mask(self) -> np.ndarray:
        return self.winner >= 0


def load_image(path: str | Path) -> RangeImage:
    """The bands, labels and pixel mask of a saved frame: a third of ``load_frame``'s reading
    (measured: 15 against 39 ms a 64 x 512 frame), so that batches for training come quickly."""
    meta, a = _open(path, ("bands", "labels", "winner"))
    if a["bands"].shape != (len(meta["band_names"]), *a["labels"].shape) or a["winner"].shape != a["labels"].shape:
        raise CloudFormatError(path, f"inconsistent range frame: bands {a['bands'].shape}, labels "
                                     f"{a['labels'].shape}, winner {a['winner'].shape}")
    return RangeImage(a["bands"], tuple(meta["band_names"]), a["labels"], a["winner"], str(meta["frame"]))


def _check_shapes(path: Path, a: Mapping[str, np.ndarray], n_bands: int) -> None:
    hw = a["labels"].shape
    n = a["rows"].shape
    problems = []
    if a["bands"].shape != (n_bands, *hw):
        problems.append(f"bands {a['bands'].shape} for {n_bands} band names and labels {hw}")
    if a["winner"].shape != hw:
        problems.append(f"winner {a['winner'].shape} differs from labels {hw}")
    for name in ("cols", "point_class", "point_range"):
        if a[name].shape != n:
            problems.append(f"{name} {a[name].shape} differs from rows {n}")
    if a["xyz"].shape != (*n, 3):
        problems.append(f"xyz {a['xyz'].shape} for {n[0] if n else 0} points")
    if problems:
        raise CloudFormatError(path, "inconsistent range frame: " + "; ".join(problems))
