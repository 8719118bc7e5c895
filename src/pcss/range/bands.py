"""The bands of a range image: per-point values, their statistics, their normalisation.

Bands (``BANDS``), thesis section 3.4.2.2:

- ``x, y, z, range, intensity``: the point's coordinates in the tile's frame (for scans the
  sensor frame), its range |xyz| (the sensor at the origin) and its intensity (remission);
- the seven eigen features of eqs. 3.5-3.11, from the frame's feature table at one scale
  (``pcss.features``, columns such as ``planarity_m50``): ``linearity, planarity, sphericity``
  (the thesis's scattering; ``scattering`` is accepted as a name), ``omnivariance,
  anisotropy, eigenentropy, surface_variation``, with the registry's definitions (normalised
  eigenvalues, eigenentropy with its minus sign: ``pcss.features.registry`` says where they
  differ from the thesis's printed formulas); NaN where a point's neighbourhood has too few
  points (or the point is a no-return);
- ``normal_angle``: the angle in degrees between the local normal and the vertical,
  arccos(1 - verticality) with the cached ``verticality`` = 1 - |n_z| (0 on flat ground, 90 on
  a wall). The thesis names a "normal angle" without a formula. Not the feature registry's
  ``normal_angle`` (angle to the viewing ray, radians): that one needs its own feature column,
  this one is read from the verticality every feature table has.

``BAND_SETS``: ``xyz`` (the thesis's "without features": 3 bands) and ``features`` (xyz and the
seven eigen features: 10 bands, "with features", Tables 3.5-3.6); any explicit list of band
names works too.

Normalisation: ``BandStats`` holds each band's count, mean and sum of squared deviations over
the filled pixels of many frames (finite values only: undefined features do not count),
streamed frame by frame and merged exactly (Chan et al.'s pairwise update), so the training
split's statistics come from per-frame records. ``normalise`` standardises with them, sets
undefined values (NaN) to 0 (the mean) and empty pixels to 0, and appends the mask (1 = the
pixel shows a point) as a last band, so a network tells "empty" from "at the mean". For the
density-shift concern (features of a sparse far scene against a dense near one), each frame can
be standardised with its own statistics instead (``stats="frame"``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pyarrow as pa

from pcss.errors import CloudFormatError, ConfigError
from pcss.features.columns import column, scale_name, scale_of

POINT_BANDS = ("x", "y", "z", "range", "intensity")
EIGEN_BANDS = ("linearity", "planarity", "sphericity", "omnivariance", "anisotropy",
               "eigenentropy", "surface_variation")
# band -> the feature column it is derived from
DERIVED = {"normal_angle": "verticality"}
BANDS = POINT_BANDS + EIGEN_BANDS + tuple(DERIVED)
BAND_SETS = {"xyz": ("x", "y", "z"), "features": ("x", "y", "z") + EIGEN_BANDS}
ALIASES = {"scattering": "sphericity"}


def resolve_bands(names: str | Sequence[str] | None) -> list[str]:
    """Band names from a set name (``xyz``, ``features``), a list, or None (every band)."""
    if names is None:
        return list(BANDS)
    if isinstance(names, str):
        if names not in BAND_SETS:
            raise ConfigError(f"unknown band set {names!r}; use one of {sorted(BAND_SETS)} or a list of {list(BANDS)}")
        return list(BAND_SETS[names])
    out = [ALIASES.get(n, n) for n in names]
    unknown = [n for n in out if n not in BANDS]
    if unknown:
        raise ConfigError(f"unknown band(s) {unknown}; known: {list(BANDS)}")
    if len(set(out)) != len(out):
        raise ConfigError(f"bands listed twice in {list(names)}")
    return out


def needs_features(names: Sequence[str]) -> bool:
    """Whether any of the bands comes from a feature table."""
    return any(n not in POINT_BANDS for n in resolve_bands(names))


def _scale(scale) -> str:
    text = str(scale)
    return scale_of(text) if "-" in text else scale_name(text)


def feature_columns(names: Sequence[str], scale) -> dict[str, str]:
    """Feature-table column of each feature band (``planarity`` -> ``planarity_m50``) at
    ``scale``: a spec (``m50-d0.5``) or a scale name (``m50``)."""
    suffix = _scale(scale)
    return {n: column(DERIVED.get(n, n), suffix) for n in resolve_bands(names) if n not in POINT_BANDS}


def normal_angle(verticality: np.ndarray) -> np.ndarray:
    """Degrees between the normal and the vertical from verticality = 1 - |n_z| (NaN stays)."""
    v = np.asarray(verticality, np.float64)
    with np.errstate(invalid="ignore"):
        return np.degrees(np.arccos(np.clip(1.0 - v, 0.0, 1.0))).astype(np.float32)


def _column(table: pa.Table, name: str, where) -> np.ndarray:
    if name not in table.column_names:
        raise CloudFormatError(where, f"no column {name!r} (has {table.column_names[:12]})")
    return table.column(name).to_numpy(zero_copy_only=False)


def point_bands(tile: pa.Table, features: pa.Table | None, names: Sequence[str] | str | None,
                scale=None, *, tile_name=None, features_name=None) -> np.ndarray:
    """(n, C) float32: the bands ``names`` of every point of ``tile`` (a canonical cloud table)
    from its columns and the row-aligned feature table ``features`` at ``scale``; NaN where a
    feature is undefined. ``tile_name`` / ``features_name`` name the files in errors."""
    names = resolve_bands(names)
    n = tile.num_rows
    out = np.empty((n, len(names)), np.float32)
    cols = feature_columns(names, scale) if needs_features(names) else {}
    if cols and features is None:
        raise ConfigError(f"bands {sorted(cols)} need the frame's feature table")
    if cols and features.num_rows != n:
        raise CloudFormatError(features_name, f"feature table has {features.num_rows} rows, its tile {n}")
    xyz = None
    for j, name in enumerate(names):
        if name in ("x", "y", "z"):
            out[:, j] = _column(tile, name, tile_name)
        elif name == "range":
            if xyz is None:
                xyz = np.column_stack([_column(tile, c, tile_name) for c in "xyz"]).astype(np.float64)
            out[:, j] = np.sqrt(np.einsum("ij,ij->i", xyz, xyz))
        elif name == "intensity":
            out[:, j] = _column(tile, "intensity", tile_name)
        elif name in DERIVED:
            out[:, j] = normal_angle(_column(features, cols[name], features_name))
        else:
            out[:, j] = _column(features, cols[name], features_name)
    return out


@dataclass(frozen=True)
class BandStats:
    """Per band: the number of finite values over filled pixels, their mean and their sum of
    squared deviations (``m2``); ``std`` is the population standard deviation."""

    names: tuple[str, ...]
    count: np.ndarray     # int64 (C,)
    mean: np.ndarray      # float64 (C,), NaN where count is 0
    m2: np.ndarray        # float64 (C,)

    @property
    def std(self) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.count > 0, np.sqrt(self.m2 / np.maximum(self.count, 1)), np.nan)

    @classmethod
    def empty(cls, names: Sequence[str]) -> "BandStats":
        c = len(names)
        return cls(tuple(names), np.zeros(c, np.int64), np.full(c, np.nan), np.zeros(c))

    @classmethod
    def of_image(cls, image: np.ndarray, mask: np.ndarray, names: Sequence[str] | None = None) -> "BandStats":
        """The statistics of one (C, H, W) image over its filled pixels ``mask`` (H, W)."""
        image = np.asarray(image)
        mask = np.asarray(mask, bool)
        if image.ndim != 3 or mask.shape != image.shape[1:]:
            raise ValueError(f"image {image.shape} and mask {mask.shape}: expected (C, H, W) and (H, W)")
        names = tuple(names) if names is not None else tuple(f"band{i}" for i in range(image.shape[0]))
        if len(names) != image.shape[0]:
            raise ValueError(f"{len(names)} band names for {image.shape[0]} bands")
        values = image[:, mask].astype(np.float64)
        finite = np.isfinite(values)
        count = finite.sum(axis=1)
        total = np.where(finite, values, 0.0).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
        dev = np.where(finite, values - np.nan_to_num(mean)[:, None], 0.0)
        return cls(names, count.astype(np.int64), mean, np.einsum("ij,ij->i", dev, dev))

    @classmethod
    def accumulate(cls, images: Iterable[np.ndarray], masks: Iterable[np.ndarray],
                   names: Sequence[str] | None = None) -> "BandStats":
        """The statistics of many frames' filled pixels, one frame at a time."""
        return cls.merge(cls.of_image(image, mask, names) for image, mask in zip(images, masks))

    of_frames = accumulate

    @classmethod
    def merge(cls, parts: Iterable["BandStats"]) -> "BandStats":
        """The statistics of the union of the parts' pixels (exact, in any order)."""
        out = None
        for part in parts:
            out = part if out is None else out._plus(part)
        if out is None:
            raise ValueError("no band statistics to merge")
        return out

    def _plus(self, other: "BandStats") -> "BandStats":
        if tuple(other.names) != tuple(self.names):
            raise ValueError(f"band statistics of bands {list(other.names)} and {list(self.names)}")
        na, nb = self.count.astype(np.float64), other.count.astype(np.float64)
        n = na + nb
        ma, mb = np.nan_to_num(self.mean), np.nan_to_num(other.mean)
        delta = mb - ma
        with np.errstate(invalid="ignore", divide="ignore"):
            share = np.where(n > 0, nb / np.maximum(n, 1), 0.0)
        mean = np.where(n > 0, ma + delta * share, np.nan)
        m2 = self.m2 + other.m2 + delta * delta * na * share
        return BandStats(self.names, self.count + other.count, mean, m2)

    def select(self, names: Sequence[str]) -> "BandStats":
        """The statistics of ``names`` only, in that order."""
        missing = [n for n in names if n not in self.names]
        if missing:
            raise ValueError(f"no statistics for band(s) {missing} (have {list(self.names)})")
        idx = [self.names.index(n) for n in names]
        return BandStats(tuple(names), self.count[idx], self.mean[idx], self.m2[idx])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (NaN as None): names, count, mean, std and m2 (what merging needs)."""
        def listed(a):
            return [None if not np.isfinite(v) else float(v) for v in a]
        return {"names": list(self.names), "count": [int(c) for c in self.count],
                "mean": listed(self.mean), "std": listed(self.std), "m2": listed(self.m2)}

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> "BandStats":
        def array(key):
            return np.array([np.nan if v is None else float(v) for v in doc[key]], np.float64)
        count = np.asarray(doc["count"], np.int64)
        m2 = array("m2") if "m2" in doc else array("std") ** 2 * count
        return cls(tuple(doc["names"]), count, array("mean"), np.nan_to_num(m2))


def normalise(image: np.ndarray, mask: np.ndarray, stats: BandStats | str,
              names: Sequence[str] | None = None) -> np.ndarray:
    """(C + 1, H, W) float32 network input of a (C, H, W) image of un-normalised bands.

    Each band is standardised, (v - mean) / std, with ``stats`` (``BandStats``; ``"frame"``:
    the image's own statistics); a band of zero or unknown spread is divided by 1. Undefined
    values (NaN) become 0 (the mean) and empty pixels 0; the last band is the mask (1.0 where
    the pixel shows a point). ``names``: pick these bands of ``stats`` (default: all, in order).
    """
    image = np.asarray(image)
    mask = np.asarray(mask, bool)
    if isinstance(stats, str):
        if stats != "frame":
            raise ValueError(f"stats must be BandStats or 'frame', got {stats!r}")
        stats = BandStats.of_image(image, mask, names)
    elif names is not None:
        stats = stats.select(names)
    if len(stats.names) != image.shape[0]:
        raise ValueError(f"statistics of {len(stats.names)} bands for an image of {image.shape[0]}")
    mean = np.nan_to_num(stats.mean).astype(np.float32)
    std = stats.std
    std = np.where(np.isfinite(std) & (std > 0), std, 1.0).astype(np.float32)
    out = np.empty((image.shape[0] + 1, *image.shape[1:]), np.float32)
    np.subtract(image, mean[:, None, None], out=out[:-1], dtype=np.float32)
    out[:-1] /= std[:, None, None]
    np.nan_to_num(out[:-1], copy=False, nan=0.0, posinf=0.0, neginf=0.0)
    out[:-1, ~mask] = 0.0
    out[-1] = mask
    return out
