"""The registry of per-point features: formula, reference, NaN rule, one function each.

Two kinds of entries:

- ``neighbourhood`` features are numba functions of a primitive vector ``p`` (layout in
  ``kernels.py``: neighbour count n, eigenvalues l1 >= l2 >= l3 of the neighbourhood's
  covariance, the unit normal (eigenvector of l3), z max - z min, the support radius R,
  the roughness, and the point's offset from the sensor). They get one column per scale,
  ``{name}_{scale}``, and NaN wherever n < ``min_neighbours`` (never a silent zero).
- ``point`` features depend on the point alone (height, range, intensity): one column,
  no scale suffix, computed with numpy from the named inputs.

A new neighbourhood feature is one ``@nb.njit(**_INLINE)`` function of ``p``, one entry in
``FEATURES`` and one branch in ``feature_value`` (same order; ``tests/features/test_registry``
checks it). Anything beyond the primitives needs a new primitive in ``kernels._finish``.

Conventions (standard definitions, Weinmann et al. 2015 and CloudCompare):

- Covariance divisor n (population; thesis eqs. 2.13, 4.4 - its eq. 3.4 prints n - 1). Ratio
  features do not depend on it; ``sum_of_eigenvalues`` and ``eigenvalue_*`` do (jakteristics
  divides by n - 1: multiply its values by (n - 1) / n to compare).
- e_i = l_i / (l1 + l2 + l3) are the normalised eigenvalues, used by omnivariance and
  eigenentropy (the ratio features are the same with l_i or e_i).
- The query point belongs to its own neighbourhood and counts in n.
- Eigen-based features need n >= 3 (two points fix only a line: no plane, no normal); they
  are also NaN where the covariance is zero (coincident points: 0 / 0). CloudCompare asks for
  n >= 4, jakteristics computes n = 2, pgeof returns zeros below its k_min: none is followed.
- Where l3 is 0 up to rounding (three points, exact planes) it carries rounding noise of
  about 1e-16 l1; omnivariance, a cube root, turns that into values of order 1e-6.

Where the thesis's printed formulas differ (Atik, *Investigation of AI-based point cloud
semantic segmentation*: Table 2.2, eqs. 3.5-3.11, 4.5-4.13):

- eigenentropy: printed as sum l_i ln l_i (Table 2.2, eqs. 3.10, 4.10): no minus sign and raw
  eigenvalues, which is neither an entropy nor scale-invariant. Here -sum e_i ln e_i
  (0 ln 0 = 0), as Weinmann et al. 2015. jakteristics computes -sum l_i ln l_i on raw
  (n - 1) eigenvalues.
- omnivariance: printed with raw eigenvalues (cube root of l1 l2 l3, m^2); here with e_i.
- verticality: Table 2.2 prints 1 - <[0 0 1], lambda_3>, i.e. one minus the z component of the
  eigenvector of the smallest eigenvalue (the normal); eq. 4.12 prints 1 - l3 / (l1 + l2 + l3),
  which is 1 - surface variation (eq. 4.11), a misprint. Here 1 - |n_z| (the absolute value,
  because an eigenvector's sign is arbitrary), as CloudCompare and jakteristics: 1 on a
  vertical wall, 0 on flat ground. pgeof's ``Verticality``/``VerticalityPGEOF`` are other
  variants (not comparable).
- sphericity is the thesis's "scattering" (eq. 3.7); ``scattering`` is accepted as an alias.
- normal change rate: listed in Table 2.2 without a formula. In CloudCompare it *is* the
  surface variation l3 / (l1 + l2 + l3); both names are kept (the thesis lists both), with the
  same values.
- roughness, volume density: Table 2.2 gives no formula ("other features"); CloudCompare's
  definitions are used (see the entries).
- "Calculated values are normalized" (section 2.4.10) is read as "normalised eigenvalues";
  features are not rescaled to [0, 1] here (the classifiers standardise them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numba as nb
import numpy as np

from pcss.features.kernels import (P_DZ, P_L1, P_L2, P_L3, P_N, P_NX, P_NY, P_NZ, P_R, P_ROUGH,
                                   P_RX, P_RY, P_RZ)

_JIT = dict(cache=True, nogil=True, error_model="numpy")
_INLINE = dict(_JIT, inline="always")
EIGEN_MIN = 3


@dataclass(frozen=True)
class Feature:
    """One per-point feature."""

    name: str
    kind: str                     # "neighbourhood" or "point"
    formula: str
    reference: str
    min_neighbours: int = 1       # NaN where the neighbourhood has fewer points
    unit: str = "1"
    thesis: str = ""              # where the thesis uses it, and how its formula differs
    inputs: tuple[str, ...] = ()  # point features: the arrays the function takes
    fn: Callable = field(default=None, repr=False, compare=False)


# --- neighbourhood features: functions of the primitive vector p -----------------------------

@nb.njit(**_INLINE)
def _sum(p):
    return p[P_L1] + p[P_L2] + p[P_L3]


@nb.njit(**_INLINE)
def sum_of_eigenvalues(p):
    return _sum(p)


@nb.njit(**_INLINE)
def omnivariance(p):
    s = _sum(p)
    return np.cbrt(p[P_L1] * p[P_L2] * p[P_L3]) / s


@nb.njit(**_INLINE)
def _xlogx(e):
    return e * math.log(e) if e > 0.0 else 0.0 * e   # 0 ln 0 = 0; NaN stays NaN


@nb.njit(**_INLINE)
def eigenentropy(p):
    s = _sum(p)
    return -(_xlogx(p[P_L1] / s) + _xlogx(p[P_L2] / s) + _xlogx(p[P_L3] / s))


@nb.njit(**_INLINE)
def anisotropy(p):
    return (p[P_L1] - p[P_L3]) / p[P_L1]


@nb.njit(**_INLINE)
def planarity(p):
    return (p[P_L2] - p[P_L3]) / p[P_L1]


@nb.njit(**_INLINE)
def linearity(p):
    return (p[P_L1] - p[P_L2]) / p[P_L1]


@nb.njit(**_INLINE)
def surface_variation(p):
    return p[P_L3] / _sum(p)


@nb.njit(**_INLINE)
def sphericity(p):
    return p[P_L3] / p[P_L1]


@nb.njit(**_INLINE)
def verticality(p):
    return 1.0 - abs(p[P_NZ]) if p[P_L1] > 0.0 else np.nan   # no normal for coincident points


@nb.njit(**_INLINE)
def roughness(p):
    return p[P_ROUGH]


@nb.njit(**_INLINE)
def normal_change_rate(p):
    return surface_variation(p)


@nb.njit(**_INLINE)
def volume_density(p):
    r = p[P_R]
    return p[P_N] / (4.0 / 3.0 * math.pi * r * r * r) if r > 0.0 else np.nan


@nb.njit(**_INLINE)
def height_difference(p):
    return p[P_DZ]


@nb.njit(**_INLINE)
def normal_angle(p):
    rng = math.sqrt(p[P_RX] ** 2 + p[P_RY] ** 2 + p[P_RZ] ** 2)
    if not (rng > 0.0 and p[P_L1] > 0.0):
        return np.nan
    c = abs(p[P_NX] * p[P_RX] + p[P_NY] * p[P_RY] + p[P_NZ] * p[P_RZ]) / rng
    return math.acos(min(c, 1.0))


@nb.njit(**_INLINE)
def eigenvalue_1(p):
    return p[P_L1]


@nb.njit(**_INLINE)
def eigenvalue_2(p):
    return p[P_L2]


@nb.njit(**_INLINE)
def eigenvalue_3(p):
    return p[P_L3]


# --- point features: numpy functions of their inputs ----------------------------------------

def height(z: np.ndarray, z_offset: float = 0.0) -> np.ndarray:
    return (np.asarray(z, np.float64) + z_offset).astype(np.float32)


def range_(xyz: np.ndarray, sensor_origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    d = np.asarray(xyz, np.float64) - np.asarray(sensor_origin, np.float64)
    return np.sqrt(np.einsum("ij,ij->i", d, d)).astype(np.float32)


def height_above_ground(xyz: np.ndarray, ground) -> np.ndarray:
    return ground.height_above(xyz)


def intensity(intensity: np.ndarray) -> np.ndarray:
    return np.asarray(intensity).astype(np.float32)


_W15 = "Weinmann et al. 2015, ISPRS J. 105:286-304, Table 1"
_CC = ("CloudCompare 'Compute geometric features' (CCCoreLib Neighbourhood::computeFeature, "
       "GeometricalAnalysisTools)")

FEATURES: tuple[Feature, ...] = (
    Feature("sum_of_eigenvalues", "neighbourhood", "l1 + l2 + l3 (raw eigenvalues, divisor n)",
            _W15, EIGEN_MIN, "m^2", "Table 2.2", fn=sum_of_eigenvalues),
    Feature("omnivariance", "neighbourhood", "(e1 e2 e3)^(1/3)", _W15, EIGEN_MIN, "1",
            "Table 2.2, eqs. 3.8, 4.8 print raw l_i", fn=omnivariance),
    Feature("eigenentropy", "neighbourhood", "-(e1 ln e1 + e2 ln e2 + e3 ln e3), 0 ln 0 = 0", _W15,
            EIGEN_MIN, "1", "Table 2.2, eqs. 3.10, 4.10 print +sum l_i ln l_i", fn=eigenentropy),
    Feature("anisotropy", "neighbourhood", "(l1 - l3) / l1", _W15, EIGEN_MIN, "1",
            "Table 2.2, eqs. 3.9, 4.9", fn=anisotropy),
    Feature("planarity", "neighbourhood", "(l2 - l3) / l1", _W15, EIGEN_MIN, "1",
            "Table 2.2, eqs. 3.6, 4.6", fn=planarity),
    Feature("linearity", "neighbourhood", "(l1 - l2) / l1", _W15, EIGEN_MIN, "1",
            "Table 2.2, eqs. 3.5, 4.5", fn=linearity),
    Feature("surface_variation", "neighbourhood", "l3 / (l1 + l2 + l3)",
            _W15 + " (change of curvature)", EIGEN_MIN, "1", "Table 2.2, eqs. 3.11, 4.11",
            fn=surface_variation),
    Feature("sphericity", "neighbourhood", "l3 / l1", _W15 + " (scattering)", EIGEN_MIN, "1",
            "Table 2.2, eq. 4.7; 'scattering' in eq. 3.7", fn=sphericity),
    Feature("verticality", "neighbourhood", "1 - |n_z|, n the unit eigenvector of l3", _CC,
            EIGEN_MIN, "1", "Table 2.2 (1 - <[001], e3>); eq. 4.12 misprints 1 - l3/sum",
            fn=verticality),
    Feature("height", "point", "z + z offset: the point's elevation in the tile's frame and "
            "unit (metres), not normalised to the ground", "Table 2.2 (Z_i)", 1, "m",
            "Table 2.2; Chapter 3 'height'", inputs=("z", "offset"), fn=height),
    Feature("height_above_ground", "point", "z minus the terrain under the point, from a ground "
            "model fitted to the whole cloud (pcss.features.ground: progressive morphological "
            "filter on cell minima)", "Zhang et al. 2003, IEEE TGRS 41(4):872-882", 1, "m",
            "beyond the thesis: replaces Table 2.2's absolute z in a Chapter 2 variant",
            inputs=("xyz", "ground"), fn=height_above_ground),
    Feature("roughness", "neighbourhood", "distance from the point to the least-squares plane "
            "of its neighbours, the point itself left out (as CloudCompare; needs 3 others)",
            _CC, 4, "m", "Table 2.2 (no formula)", fn=roughness),
    Feature("normal_change_rate", "neighbourhood", "l3 / (l1 + l2 + l3): CloudCompare's normal "
            "change rate is the surface variation (same values)", _CC, EIGEN_MIN, "1",
            "Table 2.2 (no formula)", fn=normal_change_rate),
    Feature("volume_density", "neighbourhood", "n / (4/3 pi R^3), n counting the point, R the "
            "support radius (r; kNN: the k-th distance if k were found, else d; min count: "
            "max(d, the m-th distance))", _CC, 1, "m^-3", "Table 2.2 (no formula)",
            fn=volume_density),
    Feature("height_difference", "neighbourhood", "z_max - z_min over the neighbourhood",
            "thesis eq. 4.13", 2, "m", "eq. 4.13", fn=height_difference),
    Feature("range", "point", "|xyz - sensor origin|", "thesis section 3.4.2.2", 1, "m",
            "Chapter 3 range-image band", inputs=("xyz", "sensor_origin"), fn=range_),
    Feature("intensity", "point", "the return intensity, as stored", "thesis section 3.4.2.2", 1,
            "sensor units", "Chapter 3 range-image band", inputs=("intensity",), fn=intensity),
    Feature("normal_angle", "neighbourhood", "arccos(|n . (p - o)| / |p - o|): angle between the "
            "normal line and the viewing ray from sensor origin o, radians in [0, pi/2]",
            "thesis section 3.4.2.2 (no formula)", EIGEN_MIN, "rad", "Chapter 3 range-image band",
            fn=normal_angle),
    Feature("eigenvalue_1", "neighbourhood", "l1 (divisor n)", "not in the thesis: diagnostics",
            EIGEN_MIN, "m^2", fn=eigenvalue_1),
    Feature("eigenvalue_2", "neighbourhood", "l2 (divisor n)", "not in the thesis: diagnostics",
            EIGEN_MIN, "m^2", fn=eigenvalue_2),
    Feature("eigenvalue_3", "neighbourhood", "l3 (divisor n)", "not in the thesis: diagnostics",
            EIGEN_MIN, "m^2", fn=eigenvalue_3),
)

BY_NAME = {f.name: f for f in FEATURES}
ALIASES = {"scattering": "sphericity", "eigenvalue_sum": "sum_of_eigenvalues"}
# The thesis's geometric set (Table 2.2 + eq. 4.13): the default of compute_features.
GEOMETRIC = ("sum_of_eigenvalues", "omnivariance", "eigenentropy", "anisotropy", "planarity",
             "linearity", "surface_variation", "sphericity", "verticality", "height", "roughness",
             "normal_change_rate", "volume_density", "height_difference")
RANGE_IMAGE = ("range", "intensity", "normal_angle")

NEIGHBOURHOOD = tuple(f for f in FEATURES if f.kind == "neighbourhood")
MIN_NEIGHBOURS = np.array([f.min_neighbours for f in NEIGHBOURHOOD], np.float64)


@nb.njit(**_INLINE)
def feature_value(f, p):
    """Value of NEIGHBOURHOOD[f] for primitives p: keep in the order of FEATURES (tested)."""
    if f == 0:
        return sum_of_eigenvalues(p)
    if f == 1:
        return omnivariance(p)
    if f == 2:
        return eigenentropy(p)
    if f == 3:
        return anisotropy(p)
    if f == 4:
        return planarity(p)
    if f == 5:
        return linearity(p)
    if f == 6:
        return surface_variation(p)
    if f == 7:
        return sphericity(p)
    if f == 8:
        return verticality(p)
    if f == 9:
        return roughness(p)
    if f == 10:
        return normal_change_rate(p)
    if f == 11:
        return volume_density(p)
    if f == 12:
        return height_difference(p)
    if f == 13:
        return normal_angle(p)
    if f == 14:
        return eigenvalue_1(p)
    if f == 15:
        return eigenvalue_2(p)
    if f == 16:
        return eigenvalue_3(p)
    return np.nan


def resolve(names) -> list[str]:
    """Validated feature names (aliases resolved, duplicates dropped, order kept)."""
    if names is None:
        return list(GEOMETRIC)
    if isinstance(names, str):
        names = [names]
    out = []
    for name in names:
        real = ALIASES.get(name, name)
        if real not in BY_NAME:
            raise ValueError(f"unknown feature {name!r}; known: {sorted(BY_NAME)} "
                             f"(aliases {sorted(ALIASES)})")
        if real not in out:
            out.append(real)
    return out


@nb.njit(parallel=True, **_JIT)
def evaluate(P, cols, min_neighbours, out, first, counts):
    """Write the selected neighbourhood features of primitives ``P`` (nq, S, NP) into ``out``,
    and the neighbour counts into ``counts`` (S, ...; int32).

    ``cols[s, f]`` is the output row of ``NEIGHBOURHOOD[f]`` at scale s (-1: not wanted);
    query q goes to column ``first + q``. Values are NaN where n < min_neighbours[f].
    """
    block = 256   # whole blocks per thread: no false sharing of output cache lines
    for b in nb.prange((P.shape[0] + block - 1) // block):
        for q in range(b * block, min((b + 1) * block, P.shape[0])):
            for s in range(P.shape[1]):
                p = P[q, s]
                counts[s, first + q] = np.int32(p[P_N])   # a whole number: exact
                for f in range(cols.shape[1]):
                    c = cols[s, f]
                    if c >= 0:
                        ok = p[P_N] >= min_neighbours[f]
                        out[c, first + q] = feature_value(f, p) if ok else np.nan
