"""Labelled triangle meshes and ray casting, the core of the synthetic scene generators.

A scene is one triangle soup with per-triangle attributes (label, colour, reflectance, instance,
surface kind, texture pattern). It is built from primitives (boxes, prisms, cylinders, tubes,
height fields, clouds of small "leaf" triangles) and ray cast with open3d's Embree-backed
``RaycastingScene``; the primitive id of every hit indexes the attribute arrays, so each point
inherits the label of the triangle it came from. Occlusion is therefore exact: roofs are dense
and facades sparse from the air, the street behind a parked car is empty for a mobile scanner.

Everything is vectorised over triangles and rays; the only Python loops run over objects
(a few hundred per scene), never over points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Surface kinds: how a surface interacts with a laser pulse.
OPAQUE = 0      # stops the pulse
FOLIAGE = 1     # leaves: the pulse goes on past the hit (multiple returns)
WIRE = 2        # thin wires modelled with the beam footprint's radius; hits snap onto the axis

# Texture patterns evaluated at the hit point (so that geometry stays identical).
PLAIN = 0
ROAD = 1        # road markings: same surface, other label / colour / intensity
FACADE = 2      # windows: other colour / intensity, same label


def rng_for(seed: int, *stream: int) -> np.random.Generator:
    """An independent, reproducible generator for one purpose (`stream`) of one seed."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), *[int(s) for s in stream]]))


@dataclass
class Mesh:
    """A triangle soup with per-triangle attributes (all arrays indexed by triangle)."""

    vertices: np.ndarray      # (V, 3) float64, local scene coordinates (metres)
    triangles: np.ndarray     # (T, 3) int64
    label: np.ndarray         # (T,) int32, the dataset's native class id
    color: np.ndarray         # (T, 3) uint8
    reflectance: np.ndarray   # (T,) float32 in [0, 1]
    instance: np.ndarray      # (T,) int32, object id (0 for stuff)
    kind: np.ndarray          # (T,) int8, OPAQUE / FOLIAGE / WIRE
    pattern: np.ndarray       # (T,) int8, PLAIN / ROAD / FACADE
    axis: np.ndarray          # (T, 6) float64, wire segment end points (NaN for non-wires)

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])


class MeshBuilder:
    """Collects primitives with their attributes; `build()` concatenates them into a Mesh."""

    def __init__(self) -> None:
        self._parts: list[tuple] = []
        self._n_vertices = 0
        self._next_instance = 1

    def new_instance(self) -> int:
        self._next_instance += 1
        return self._next_instance - 1

    def add(self, vertices: np.ndarray, triangles: np.ndarray, label: int, color=(128, 128, 128),
            reflectance: float | np.ndarray = 0.3, instance: int = 0, kind: int = OPAQUE,
            pattern: int = PLAIN, axis: np.ndarray | None = None) -> None:
        vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
        n = triangles.shape[0]
        if n == 0:
            return
        color = np.broadcast_to(np.asarray(color, dtype=np.uint8), (n, 3))
        refl = np.broadcast_to(np.asarray(reflectance, dtype=np.float32), (n,))
        if axis is None:
            axis = np.full((n, 6), np.nan)
        self._parts.append((vertices, triangles + self._n_vertices, np.full(n, label, np.int32),
                            color, refl, np.full(n, instance, np.int32), np.full(n, kind, np.int8),
                            np.full(n, pattern, np.int8), np.asarray(axis, np.float64).reshape(n, 6)))
        self._n_vertices += vertices.shape[0]

    def build(self) -> Mesh:
        if not self._parts:
            raise ValueError("empty scene")
        cols = list(zip(*self._parts))
        return Mesh(*(np.concatenate(c) for c in cols))


# ----------------------------------------------------------------------------- primitives

_BOX_TRIANGLES = np.array([
    [0, 2, 1], [0, 3, 2],   # bottom (z-)
    [4, 5, 6], [4, 6, 7],   # top (z+)
    [0, 1, 5], [0, 5, 4],   # y-
    [1, 2, 6], [1, 6, 5],   # x+
    [2, 3, 7], [2, 7, 6],   # y+
    [3, 0, 4], [3, 4, 7],   # x-
])


def box(center, size, yaw: float = 0.0, bottom: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """An oriented box around `center` with `size` (dx, dy, dz), turned by `yaw` (rad) about z."""
    cx, cy, cz = center
    hx, hy, hz = np.asarray(size, float) / 2
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    c, s = np.cos(yaw), np.sin(yaw)
    xy = corners @ np.array([[c, s], [-s, c]]) + [cx, cy]
    v = np.vstack([np.column_stack([xy, np.full(4, cz - hz)]), np.column_stack([xy, np.full(4, cz + hz)])])
    tris = _BOX_TRIANGLES if bottom else _BOX_TRIANGLES[2:]
    return v, tris


def boxes(centers: np.ndarray, sizes: np.ndarray, yaw: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Many oriented boxes at once (vectorised `box`)."""
    centers = np.asarray(centers, float).reshape(-1, 3)
    n = centers.shape[0]
    half = np.broadcast_to(np.asarray(sizes, float), (n, 3)) / 2
    yaw = np.broadcast_to(np.asarray(yaw, float), (n,))
    sx = np.array([-1, 1, 1, -1, -1, 1, 1, -1], float)
    sy = np.array([-1, -1, 1, 1, -1, -1, 1, 1], float)
    sz = np.array([-1, -1, -1, -1, 1, 1, 1, 1], float)
    lx, ly, lz = half[:, :1] * sx, half[:, 1:2] * sy, half[:, 2:] * sz
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    v = np.stack([centers[:, :1] + c * lx - s * ly, centers[:, 1:2] + s * lx + c * ly,
                  centers[:, 2:] + lz], axis=-1).reshape(-1, 3)
    tris = (_BOX_TRIANGLES[None] + 8 * np.arange(n)[:, None, None]).reshape(-1, 3)
    return v, tris


def walls(polygon: np.ndarray, z0: float, z1: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertical quads along a closed counter-clockwise polygon (outward normals), z0..z1.

    `z1` may be one height or one per polygon vertex (gable ends are added separately).
    """
    p = np.asarray(polygon, float)
    k = p.shape[0]
    z1 = np.broadcast_to(np.asarray(z1, float), (k,))
    bottom = np.column_stack([p, np.full(k, z0)])
    top = np.column_stack([p, z1])
    v = np.vstack([bottom, top])
    i = np.arange(k)
    j = (i + 1) % k
    tris = np.vstack([np.column_stack([i, j, j + k]), np.column_stack([i, j + k, i + k])])
    return v, tris


def fan(polygon3d: np.ndarray, flip: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A convex (or star-shaped about its centroid) polygon as a triangle fan."""
    p = np.asarray(polygon3d, float)
    k = p.shape[0]
    v = np.vstack([p.mean(axis=0), p])
    i = np.arange(k)
    tris = np.column_stack([np.zeros(k, int), 1 + i, 1 + (i + 1) % k])
    if flip:
        tris = tris[:, [0, 2, 1]]
    return v, tris


def extrude_profile(profile_xz: np.ndarray, y0: float, y1: float) -> tuple[np.ndarray, np.ndarray]:
    """A star-shaped x-z profile (counter-clockwise seen from -y) extruded from y0 to y1."""
    p = np.asarray(profile_xz, float)
    k = p.shape[0]
    side0 = np.column_stack([p[:, 0], np.full(k, y0), p[:, 1]])
    side1 = np.column_stack([p[:, 0], np.full(k, y1), p[:, 1]])
    v0, t0 = fan(side0)
    v1, t1 = fan(side1, flip=True)
    vw = np.vstack([side0, side1])
    i = np.arange(k)
    j = (i + 1) % k
    tw = np.vstack([np.column_stack([i, j + k, j]), np.column_stack([i, i + k, j + k])])
    v = np.vstack([v0, v1, vw])
    tris = np.vstack([t0, t1 + len(v0), tw + len(v0) + len(v1)])
    return v, tris


def _frame(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors orthogonal to each (unit) direction in `direction` (n, 3)."""
    d = direction / np.linalg.norm(direction, axis=-1, keepdims=True)
    helper = np.where(np.abs(d[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    w = np.cross(d, u)
    return u, w


def tubes(p0: np.ndarray, p1: np.ndarray, radius: np.ndarray | float, sides: int = 8,
          caps: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Cylinders from p0[i] to p1[i] (vectorised); `sides` facets, optional end caps.

    Triangles come in blocks of `2*sides` (+ `2*sides` with caps) per cylinder, in input order.
    """
    p0 = np.asarray(p0, float).reshape(-1, 3)
    p1 = np.asarray(p1, float).reshape(-1, 3)
    n = p0.shape[0]
    r = np.broadcast_to(np.asarray(radius, float), (n,))[:, None, None]
    u, w = _frame(p1 - p0)
    ang = 2 * np.pi * np.arange(sides) / sides
    ring = np.cos(ang)[None, :, None] * u[:, None, :] + np.sin(ang)[None, :, None] * w[:, None, :]
    ring = ring * r
    bottom = p0[:, None, :] + ring
    top = p1[:, None, :] + ring
    parts = [bottom, top]
    if caps:
        parts += [p0[:, None, :], p1[:, None, :]]
    per = 2 * sides + (2 if caps else 0)
    v = np.concatenate(parts, axis=1).reshape(-1, 3)
    i = np.arange(sides)
    j = (i + 1) % sides
    t = [np.column_stack([i, j, j + sides]), np.column_stack([i, j + sides, i + sides])]
    if caps:
        c0, c1 = 2 * sides, 2 * sides + 1
        t += [np.column_stack([np.full(sides, c0), j, i]),
              np.column_stack([np.full(sides, c1), i + sides, j + sides])]
    t = np.vstack(t)
    tris = (t[None] + per * np.arange(n)[:, None, None]).reshape(-1, 3)
    return v, tris


def tube_polyline(points: np.ndarray, radius: float, sides: int = 6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A tube along a polyline (for wires); also returns each triangle's segment axis (T, 6)."""
    pts = np.asarray(points, float)
    p0, p1 = pts[:-1], pts[1:]
    v, tris = tubes(p0, p1, radius, sides=sides, caps=False)
    per = 2 * sides
    axis = np.repeat(np.hstack([p0, p1]), per, axis=0)
    return v, tris, axis


def heightfield(xs: np.ndarray, ys: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A regular grid surface with z[i, j] at (xs[i], ys[j]); normals up."""
    nx, ny = len(xs), len(ys)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    v = np.column_stack([gx.ravel(), gy.ravel(), np.asarray(z, float).ravel()])
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    tris = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return v, tris


def leaves(rng: np.random.Generator, centers: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray]:
    """Small equilateral triangles (side `size`) at `centers`, uniformly random orientation."""
    centers = np.asarray(centers, float).reshape(-1, 3)
    n = centers.shape[0]
    normal = rng.normal(size=(n, 3))
    u, w = _frame(normal)
    phase = rng.uniform(0, 2 * np.pi, size=(n, 1))
    ang = phase + np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])[None, :]
    rad = size / np.sqrt(3)
    v = centers[:, None, :] + rad * (np.cos(ang)[..., None] * u[:, None, :] + np.sin(ang)[..., None] * w[:, None, :])
    tris = np.arange(3 * n).reshape(n, 3)
    return v.reshape(-1, 3), tris


def leaf_area(size: float) -> float:
    return float(np.sqrt(3) / 4 * size ** 2)


def in_ellipsoid(rng: np.random.Generator, n: int, center, radii) -> np.ndarray:
    """n points uniformly inside an axis-aligned ellipsoid."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = rng.uniform(size=(n, 1)) ** (1 / 3)
    return np.asarray(center, float) + d * r * np.asarray(radii, float)


def crown(rng: np.random.Generator, center, radii, leaf_density: float, size: float) -> tuple[np.ndarray, np.ndarray]:
    """A foliage volume: leaves (one-sided area density `leaf_density` m²/m³) in an ellipsoid."""
    volume = 4 / 3 * np.pi * float(np.prod(radii))
    n = max(8, int(round(leaf_density * volume / leaf_area(size))))
    return leaves(rng, in_ellipsoid(rng, n, center, radii), size)


def foliage_box(rng: np.random.Generator, center, size_xyz, leaf_density: float, size: float,
                yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A foliage volume filling an oriented box (hedges)."""
    dims = np.asarray(size_xyz, float)
    n = max(8, int(round(leaf_density * float(np.prod(dims)) / leaf_area(size))))
    local = (rng.uniform(size=(n, 3)) - 0.5) * dims
    c, s = np.cos(yaw), np.sin(yaw)
    pts = np.column_stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1], local[:, 2]])
    return leaves(rng, pts + np.asarray(center, float), size)


def catenary(x0: np.ndarray, x1: np.ndarray, sag: float, step: float = 2.0) -> np.ndarray:
    """Points of a wire hanging between x0 and x1 (3-vectors), parabolic sag at mid-span."""
    x0, x1 = np.asarray(x0, float), np.asarray(x1, float)
    n = max(2, int(np.ceil(np.linalg.norm(x1 - x0) / step)) + 1)
    s = np.linspace(0.0, 1.0, n)[:, None]
    pts = x0 + s * (x1 - x0)
    pts[:, 2] -= 4 * sag * s[:, 0] * (1 - s[:, 0])
    return pts


# ----------------------------------------------------------------------------- ray casting

@dataclass
class Hits:
    """The first hit of each ray (rays that hit nothing are flagged by `hit == False`)."""

    hit: np.ndarray        # (n,) bool
    t: np.ndarray          # (n,) float64 distance along the unit direction (inf for misses)
    face: np.ndarray       # (n,) int64 triangle index (-1 for misses)
    normal: np.ndarray     # (n, 3) float32 triangle normal


class Raycaster:
    """open3d RaycastingScene over one Mesh; returns triangle indices to look attributes up."""

    def __init__(self, mesh: Mesh, chunk: int = 1 << 21):
        import open3d as o3d  # lazy: open3d is heavy to import

        self._o3d = o3d
        self.mesh = mesh
        self.chunk = chunk
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                                 o3d.core.Tensor(mesh.triangles.astype(np.uint32)))

    def cast(self, origins: np.ndarray, directions: np.ndarray) -> Hits:
        """First hits of rays; `directions` must be unit vectors (t is then in metres)."""
        origins = np.asarray(origins, np.float64).reshape(-1, 3)
        directions = np.asarray(directions, np.float64).reshape(-1, 3)
        n = origins.shape[0]
        t = np.empty(n, np.float64)
        face = np.empty(n, np.int64)
        normal = np.empty((n, 3), np.float32)
        for start in range(0, n, self.chunk):
            sl = slice(start, min(n, start + self.chunk))
            rays = np.hstack([origins[sl], directions[sl]]).astype(np.float32)
            out = self.scene.cast_rays(self._o3d.core.Tensor(rays))
            t[sl] = out["t_hit"].numpy()
            prim = out["primitive_ids"].numpy().astype(np.int64)
            face[sl] = prim
            normal[sl] = out["primitive_normals"].numpy()
        hit = np.isfinite(t) & (face >= 0) & (face < self.mesh.n_triangles)
        face = np.where(hit, face, -1)
        t = np.where(hit, t, np.inf)
        return Hits(hit=hit, t=t, face=face, normal=normal)


def snap_to_axis(points: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Project points onto their wire segments (axis rows: x0, y0, z0, x1, y1, z1)."""
    a, b = axis[:, :3], axis[:, 3:]
    d = b - a
    s = np.einsum("ij,ij->i", points - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
    return a + np.clip(s, 0.0, 1.0)[:, None] * d


def incidence_cosine(directions: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """|cos| of the angle between each ray and the surface normal it hit."""
    return np.abs(np.einsum("ij,ij->i", directions, normals.astype(np.float64)))
