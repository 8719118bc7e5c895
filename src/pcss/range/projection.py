"""Frames -> range images: which pixel each point falls in, and which point each pixel shows.

Spherical projection (thesis eqs. 3.1-3.2), in the RangeNet++ convention (PRBonn/lidar-bonnetal,
``laserscan.py``) that SalsaNext and the thesis's reference implementations share:

    r = |p|,  yaw = -atan2(y, x),  pitch = asin(z / r),  fov = fov_up - fov_down
    col = floor(0.5 (yaw / pi + 1) W),   row = floor((1 - (pitch - fov_down) / fov) H)

both clipped to the image: row 0 looks at ``fov_up``, the last row at ``fov_down``, column 0
backwards (yaw = -pi) with yaw growing to the right (clockwise seen from above); points above or
below the field of view land in the first or last row. (RangeNet++ writes ``pitch + |fov_down|``,
the same for a negative fov_down.) The thesis's eq. 3.2 prints asin(y / sqrt(x^2 + y^2)), which
covers only half a turn; the atan2 form is the one its reference methods use.

Points with zero range or a non-finite coordinate (the Ouster's no-returns at (0, 0, 0)) get
no pixel: row = col = -1.

Sensor grid (``GridProjection``): frames stored as the sensor's rings x columns (RELLIS-3D's
Ouster, ``read.grid``) carry ``ring`` and ``column``; there row = ring and col = column * W //
columns, so the 2048 native columns serve W = 512, 1024 or 2048 (several columns share a pixel
below the native width). Rows then do not depend on a field of view: on the RELLIS-3D sample
frame, SalsaNext's +-22.5 degrees put the 64 rings (+17.0 to -16.4 degrees) into 49 of the 64
spherical rows, two rings sharing a row 15 times, whereas the measured span gives row = ring
(tests/range/test_projection.py).

The nearest point wins a pixel (RangeNet++: points are written in order of decreasing range, so
the nearest is written last). numpy does not define which value an assignment with repeated
indices keeps, so here each pixel's points are sorted by range and the first one is taken: the
same winner, guaranteed; equal ranges go to the lower point index. Every point keeps its pixel
(``PixelMap.rows``/``cols``, original order) whether it wins it or not, so predictions of
pixels go back to all points (``PixelMap.back_project``), never to the winners only.

SemanticPOSS (Hesai Pandora, 40 lines, fov +7/-16 degrees): the thesis builds 64-row images
from it, followed here (``height=64`` over the entry's fov). 64 rows over 23 degrees are 0.36
degrees each, the 40 beams about 0.59 degrees apart, so about 40 of the 64 rows hold points and
the others stay empty, an empty row every second or third row; the networks see them as masked
pixels. Measured on synthetic 40-beam frames with the beams evenly spaced over +7/-16 degrees
(tests/range/test_projection.py): 42 rows hold points, 22 of 64 (34 %) stay empty.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from pcss.errors import ConfigError

PIXEL_GRIDS = ("angles", "sensor")   # SphericalProjection, GridProjection


def _positive_int(owner: str, name: str, value) -> None:
    if isinstance(value, bool) or int(value) != value or int(value) < 1:
        raise ConfigError(f"{owner}: {name} must be a positive integer, got {value!r}")


@dataclass
class PixelMap:
    """Each point's pixel and each pixel's point, for one frame projected to height x width.

    ``rows``, ``cols``: int32 per point in the frame's order, -1 for points without a pixel
    (zero range, non-finite); hidden points keep the pixel they fall in. ``winner``: (H, W)
    int64, the index of the point a pixel shows (the nearest), -1 where the pixel is empty.
    """

    rows: np.ndarray
    cols: np.ndarray
    height: int
    width: int
    winner: np.ndarray

    @classmethod
    def from_pixels(cls, rows: np.ndarray, cols: np.ndarray, point_range: np.ndarray,
                    height: int, width: int) -> "PixelMap":
        """The map of points with pixels (rows, cols; -1 = none) and ranges: nearest wins."""
        rows = np.asarray(rows, np.int32)
        cols = np.asarray(cols, np.int32)
        winner = _winners(rows.astype(np.int64) * width + cols, rows >= 0,
                          np.asarray(point_range), height * width)
        return cls(rows, cols, int(height), int(width), winner.reshape(height, width))

    @property
    def n_points(self) -> int:
        return int(self.rows.size)

    def pixel(self) -> np.ndarray:
        """int64 per point: row * width + col, -1 for points without a pixel."""
        return np.where(self.rows >= 0, self.rows.astype(np.int64) * self.width + self.cols, -1)

    def projected(self) -> np.ndarray:
        """bool per point: it has a pixel."""
        return self.rows >= 0

    def mask(self) -> np.ndarray:
        """(H, W) bool: the pixel shows a point (``winner >= 0``: point 0 is a point too)."""
        return self.winner >= 0

    def is_winner(self) -> np.ndarray:
        """bool per point: the point is the one its pixel shows."""
        out = np.zeros(self.n_points, bool)
        out[self.winner[self.winner >= 0]] = True
        return out

    def image(self, values: np.ndarray, fill=0) -> np.ndarray:
        """The winners' ``values``: (n,) -> (H, W); (n, C) -> (C, H, W), channels first, as the
        networks take them. Empty pixels hold ``fill``; the dtype is the values'."""
        values = np.asarray(values)
        if values.shape[0] != self.n_points:
            raise ValueError(f"{values.shape[0]} values for {self.n_points} points")
        flat = self.winner.ravel()
        full = flat >= 0
        if values.ndim == 1:
            out = np.full(flat.size, fill, dtype=values.dtype)
            out[full] = values[flat[full]]
            return out.reshape(self.height, self.width)
        out = np.full((values.shape[1], flat.size), fill, dtype=values.dtype)
        out[:, full] = values[flat[full]].T
        return out.reshape(values.shape[1], self.height, self.width)

    def back_project(self, image: np.ndarray, fill=-1) -> np.ndarray:
        """Per-point values of an (H, W) image (or (C, H, W) -> (n, C)): every point with a
        pixel takes its pixel's value, hidden points included; points without one get
        ``fill`` (the dtype widens where it cannot hold ``fill``)."""
        image = np.asarray(image)
        if image.shape[-2:] != (self.height, self.width):
            raise ValueError(f"image of shape {image.shape} for a {self.height} x {self.width} map")
        dtype = np.result_type(image.dtype, np.min_scalar_type(fill))
        pixel = self.pixel()
        has = pixel >= 0
        if image.ndim == 2:
            out = np.full(self.n_points, fill, dtype=dtype)
            out[has] = image.ravel()[pixel[has]]
            return out
        flat = image.reshape(image.shape[0], -1)
        out = np.full((self.n_points, image.shape[0]), fill, dtype=dtype)
        out[has] = flat[:, pixel[has]].T
        return out


def _winners(pixel: np.ndarray, has: np.ndarray, point_range: np.ndarray, n_pixels: int) -> np.ndarray:
    """Flat winner array: per pixel the index of its nearest point (ties: lower index), -1."""
    idx = np.flatnonzero(has)
    winner = np.full(n_pixels, -1, np.int64)
    if idx.size == 0:
        return winner
    order = idx[np.lexsort((point_range[idx], pixel[idx]))]   # by pixel, then range, then index
    p = pixel[order]
    first = np.ones(order.size, bool)
    first[1:] = p[1:] != p[:-1]
    winner[p[first]] = order[first]
    return winner


def _ranges(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """float64 coordinates, ranges and the points that can be projected (finite, range > 0)."""
    xyz = np.asarray(xyz, np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise ValueError(f"xyz must have shape (n, 3), got {xyz.shape}")
    finite = np.isfinite(xyz).all(axis=1)
    safe = np.where(finite[:, None], xyz, 0.0)
    r = np.sqrt(np.einsum("ij,ij->i", safe, safe))
    return safe, np.where(finite, r, np.nan), finite & (r > 0)


@dataclass(frozen=True)
class SphericalProjection:
    """Spherical projection to ``height`` x ``width`` over the vertical field of view
    ``fov_up`` .. ``fov_down`` (degrees); module docstring."""

    height: int = 64
    width: int = 1024
    fov_up: float = 3.0
    fov_down: float = -25.0

    kind = "angles"            # the pixel_grid name (and to_dict's kind)

    def __post_init__(self) -> None:
        _positive_int("SphericalProjection", "height", self.height)
        _positive_int("SphericalProjection", "width", self.width)
        if not float(self.fov_down) < float(self.fov_up):
            raise ConfigError(f"SphericalProjection: fov_down ({self.fov_down}) must be below fov_up ({self.fov_up})")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "height": int(self.height), "width": int(self.width),
                "fov_up": float(self.fov_up), "fov_down": float(self.fov_down)}

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> "SphericalProjection":
        return cls(int(doc["height"]), int(doc["width"]), float(doc["fov_up"]), float(doc["fov_down"]))

    def pixels(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """int32 rows and cols per point (-1: no pixel) and float64 ranges (NaN: non-finite)."""
        c, r, ok = _ranges(xyz)
        rows = np.full(len(c), -1, np.int32)
        cols = np.full(len(c), -1, np.int32)
        x, y, z, rr = c[ok, 0], c[ok, 1], c[ok, 2], r[ok]
        yaw = -np.arctan2(y, x)
        pitch = np.arcsin(np.clip(z / rr, -1.0, 1.0))
        down = np.radians(float(self.fov_down))
        fov = np.radians(float(self.fov_up)) - down
        u = np.floor(0.5 * (yaw / np.pi + 1.0) * self.width)
        v = np.floor((1.0 - (pitch - down) / fov) * self.height)
        cols[ok] = np.clip(u, 0, self.width - 1)
        rows[ok] = np.clip(v, 0, self.height - 1)
        return rows, cols, r

    def project(self, xyz: np.ndarray, ring: np.ndarray | None = None,
                column: np.ndarray | None = None) -> PixelMap:
        """The frame's PixelMap (``ring``/``column`` are ignored: the angles decide)."""
        rows, cols, r = self.pixels(xyz)
        return PixelMap.from_pixels(rows, cols, r, self.height, self.width)


@dataclass(frozen=True)
class GridProjection:
    """The sensor's own grid: row = ring, col = column * width // columns (module docstring)."""

    rings: int = 64
    columns: int = 2048
    width: int = 2048

    kind = "sensor"

    def __post_init__(self) -> None:
        for name in ("rings", "columns", "width"):
            _positive_int("GridProjection", name, getattr(self, name))

    @property
    def height(self) -> int:
        return int(self.rings)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "height": self.height, "width": int(self.width),
                "rings": int(self.rings), "columns": int(self.columns)}

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> "GridProjection":
        return cls(int(doc["rings"]), int(doc["columns"]), int(doc["width"]))

    def project(self, xyz: np.ndarray, ring: np.ndarray | None = None,
                column: np.ndarray | None = None) -> PixelMap:
        """The frame's PixelMap from its ``ring`` and ``column`` ids (zero range: no pixel)."""
        if ring is None or column is None:
            raise ValueError("GridProjection needs the frame's ring and column ids (a frame read "
                             "with its registry entry's read.grid)")
        _, r, ok = _ranges(xyz)
        ring = np.asarray(ring, np.int64)
        column = np.asarray(column, np.int64)
        if ring.shape != (len(r),) or column.shape != (len(r),):
            raise ValueError(f"ring {ring.shape} and column {column.shape} for {len(r)} points")
        if ring.size and (ring.min() < 0 or ring.max() >= self.rings
                          or column.min() < 0 or column.max() >= self.columns):
            raise ValueError(f"ring ids {ring.min()}..{ring.max()} / column ids {column.min()}.."
                             f"{column.max()} outside the {self.rings} x {self.columns} grid")
        rows = np.where(ok, ring, -1).astype(np.int32)
        cols = np.where(ok, column * self.width // self.columns, -1).astype(np.int32)
        return PixelMap.from_pixels(rows, cols, r, self.height, self.width)


Projection = SphericalProjection | GridProjection


def projection_from_dict(doc: Mapping[str, Any]) -> Projection:
    """A projection from its ``to_dict()`` (the ``kind`` key picks the class)."""
    kind = doc.get("kind", "angles")
    if kind == "angles":
        return SphericalProjection.from_dict(doc)
    if kind == "sensor":
        return GridProjection.from_dict(doc)
    raise ConfigError(f"unknown projection kind {kind!r}; use one of {PIXEL_GRIDS}")


def projection_for(dataset, width: int, height: int = 64, pixel_grid: str = "angles") -> Projection:
    """The projection of a registry ``Dataset`` (``pcss.datasets.registry``) at ``width``.

    ``pixel_grid: sensor`` gives the sensor's grid where the entry stores one (``read.grid``,
    RELLIS-3D) and falls back to the spherical projection elsewhere, so that one setting serves
    every dataset of a config; ``angles`` (the spherical projection) uses the entry's
    ``projection`` field of view.
    """
    if pixel_grid not in PIXEL_GRIDS:
        raise ConfigError(f"pixel_grid {pixel_grid!r} unknown; use one of {PIXEL_GRIDS}")
    grid = (dataset.read or {}).get("grid")
    if pixel_grid == "sensor" and grid:
        if int(grid["rings"]) != int(height):
            raise ConfigError(f"dataset {dataset.name}: the sensor grid has {grid['rings']} rings, "
                              f"the images {height} rows: use height {grid['rings']} or pixel_grid angles")
        return GridProjection(int(grid["rings"]), int(grid["columns"]), int(width))
    fov = getattr(dataset, "projection", None)
    if not fov:
        raise ConfigError(f"dataset {dataset.name}: its registry entry ({dataset.name}.yaml) gives no "
                          f"projection field of view; add projection: {{fov_up: ..., fov_down: ...}} (degrees)")
    return SphericalProjection(int(height), int(width), float(fov["fov_up"]), float(fov["fov_down"]))
