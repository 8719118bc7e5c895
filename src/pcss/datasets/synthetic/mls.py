"""A synthetic mobile-mapping (MLS) street corridor, written like Toronto-3D: binary PLY tiles.

The street (local metres): x along the track, y across (road centre at y = 0), z up (road at
z = 0). Cross-section, from the scanner's side (y < 0) to the other: facades, sidewalk with
poles (street lights, sign posts, utility poles carrying the overhead wires), trees and clutter,
curb, parking lane with parked cars, two driving lanes with a double centre line, parking lane,
curb, sidewalk with clutter, a fence and a grass front yard with bushes, facades. Road markings
are the road surface itself with another label, colour and reflectance (as in Toronto-3D),
decided by a pattern at the hit point. The street is modelled ``margin`` metres beyond both ends
(for the spinning-LiDAR frames, which look far along the street); only ``[0, length)`` is
scanned and written.

The scanner is a 360° profile scanner ``scanner_height`` above the road on the track
``y = track_offset``, its scan plane across the track, moving at ``speed`` with ``profile_rate``
profiles per second. Points per m² therefore fall off with range as in real MLS.

Density: ``density`` is the mean number of points per m² of road surface (road and road
marking) within ``density_band`` metres (horizontal, across the track) of the track line. The
angular step is derived from it analytically: for a flat road ``h`` below the scanner the mean
density over the band ``|u| <= B`` is ``atan(B/h) / (B * dtheta * a)`` with ``a`` the profile
spacing.

Files: ``L001.ply`` .. ``L00n.ply``, consecutive ``length / n_segments`` stretches along the
track, with Toronto-3D's CloudCompare fields (x, y, z float64; red, green, blue uchar;
scalar_Intensity, scalar_GPSTime, scalar_ScanAngleRank, scalar_Label float32). L002 is the test
segment, as in Toronto-3D. Intensity is 0..255 (reflectance x incidence x a mild range term);
ScanAngleRank is the profile angle from nadir in whole degrees (-180..180, positive towards +y);
GPSTime is seconds (float32, as in the real files).

Note: pcss's PLY writer adds ``pcss-columns`` header comments, and pcss reads such files with the
identity field map, so ``pcss.io.read`` returns ``scalar_Label`` etc. under those names unless
``fields={"label": "scalar_Label", ...}`` is given (real Toronto-3D files map by default).
"""

from __future__ import annotations

from dataclasses import dataclass
import logging
from pathlib import Path

import numpy as np

from pcss.datasets.synthetic import mesh as M
from pcss.datasets.synthetic.common import check_config, class_names, place, write_table

MLS_CLASSES = {0: "unclassified", 1: "road", 2: "road_marking", 3: "natural", 4: "building",
               5: "utility_line", 6: "pole", 7: "car", 8: "fence", 9: "sidewalk", 10: "curb"}
UNCLASSIFIED, ROAD, MARKING, NATURAL, BUILDING, UTILITY, POLE, CAR, FENCE, SIDEWALK, CURB = range(11)

log = logging.getLogger(__name__)

_SCENE, _SCAN = 11, 12

_FACADE_COLOURS = np.array([[150, 75, 60], [180, 160, 130], [120, 110, 105], [200, 190, 170],
                            [135, 60, 45], [170, 170, 165], [95, 85, 80], [210, 200, 185]], float)
_CAR_COLOURS = np.array([[200, 200, 205], [30, 30, 35], [120, 20, 25], [20, 40, 110], [150, 150, 155],
                         [230, 230, 230], [70, 90, 70], [160, 120, 40]], float)
_FENCE_COLOURS = np.array([[240, 240, 235], [30, 60, 40], [110, 80, 50], [60, 60, 65]], float)


@dataclass
class MlsConfig:
    """Street corridor and profile scanner. Lengths in metres, angles in degrees."""

    length: float = 24.0                # scanned and written stretch of track
    n_segments: int = 4                 # files L001..L00n along the track
    margin: float = 15.0                # street modelled beyond both ends (seen by frames)
    road_width: float = 10.0            # curb to curb
    sidewalk_width: float = 3.5
    curb_height: float = 0.15
    yard_depth: tuple = (1.5, 3.0)      # grass front yards on the far side
    building_height: tuple = (8.0, 18.0)
    building_width: tuple = (6.0, 14.0)
    cell_length: float = 6.0            # street furniture period (each segment gets at least one)
    track_offset: float = -1.5          # y of the scanner track (right-hand lane)
    scanner_height: float = 2.3         # scanner above the road
    speed: float = 5.0                  # m/s
    profile_rate: float = 100.0         # profiles per second
    density: float = 1000.0             # mean points per m² of road within density_band of the track
    density_band: float = 1.5           # horizontal half-width of that band
    max_range: float = 60.0
    range_noise: float = 0.005
    wire_radius: float = 0.015
    leaf_density: float = 1.0           # m² of leaf per m³ of crown
    origin: tuple = (627300.0, 4841960.0, 0.0)  # UTM-like offset added to local coordinates
    gps_time_start: float = 50_000.0    # GPS seconds of the week at the first profile (float32 in the file)

    def __post_init__(self) -> None:
        check_config(self, positive=("length", "n_segments", "road_width", "sidewalk_width", "curb_height",
                                     "cell_length", "scanner_height", "speed", "profile_rate", "density",
                                     "density_band", "max_range", "wire_radius"),
                     non_negative=("margin", "range_noise", "leaf_density"),
                     ranges=("yard_depth", "building_height", "building_width"), triples=("origin",))
        from pcss.errors import ConfigError

        if int(self.n_segments) != self.n_segments:
            raise ConfigError(f"MlsConfig.n_segments must be an integer, got {self.n_segments!r}")
        if abs(self.track_offset) + self.density_band >= self.road_width / 2:
            raise ConfigError("MlsConfig.track_offset and density_band put the density band off the road")


@dataclass
class StreetScene:
    """The street's labelled meshes plus what is needed to label and colour hits."""

    cfg: MlsConfig
    seed: int
    mesh: M.Mesh
    road_half: float
    segment_edges: np.ndarray     # x edges of the n_segments written stretches
    centre_line: tuple = (0.1, 0.1)   # |y| of the two yellow centre lines, width
    parking_line: float = 2.9     # |y| of the white parking-lane lines

    def track(self, x: np.ndarray, height: float) -> np.ndarray:
        """Points on the scanner track at `height` above the road."""
        x = np.asarray(x, float)
        return np.column_stack([x, np.full(x.shape, self.cfg.track_offset), np.full(x.shape, height)])

    def marking(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which road hits are on a marking, and whether it is yellow."""
        y = xyz[:, 1]
        ay = np.abs(y)
        centre_y, w = self.centre_line
        yellow = np.abs(ay - centre_y) < w / 2
        white = np.abs(ay - self.parking_line) < 0.06
        # dashed lane-edge lines near the curbs: 3 m dash, 3 m gap
        dashed = (np.abs(ay - (self.road_half - 0.35)) < 0.06) & (np.mod(xyz[:, 0], 6.0) < 3.0)
        return yellow | white | dashed, yellow

    def surface(self, face: np.ndarray, xyz: np.ndarray, rng: np.random.Generator
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Label, RGB (float 0..255) and reflectance of hits on `face` at `xyz`."""
        mesh = self.mesh
        label = mesh.label[face].copy()
        colour = mesh.color[face].astype(np.float64)
        refl = mesh.reflectance[face].astype(np.float64)
        road = mesh.pattern[face] == M.ROAD
        if road.any():
            mark, yellow = self.marking(xyz[road])
            idx = np.nonzero(road)[0]
            label[idx[mark]] = MARKING
            colour[idx[mark]] = np.where(yellow[mark, None], [[225.0, 190.0, 60.0]], [[235.0, 235.0, 230.0]])
            refl[idx[mark]] = 0.75
        facade = mesh.pattern[face] == M.FACADE
        if facade.any():
            p = xyz[facade]
            u = np.mod(p[:, 0] + p[:, 1], 3.0)
            v = np.mod(p[:, 2] - self.cfg.curb_height, 3.2)
            window = (u > 0.8) & (u < 2.2) & (v > 1.0) & (v < 2.4) & (p[:, 2] > 1.0)
            idx = np.nonzero(facade)[0][window]
            colour[idx] = [60.0, 70.0, 85.0]
            refl[idx] = 0.05
        colour = colour * (1.0 + rng.normal(0.0, 0.05, (len(face), 1))) + rng.normal(0.0, 4.0, (len(face), 3))
        return label, np.clip(np.round(colour), 0, 255), refl


def _cells(cfg: MlsConfig) -> list[tuple[float, float, bool]]:
    """Furniture cells (x0, x1, inside the written stretch), aligned with the segments."""
    seg = cfg.length / cfg.n_segments
    per = max(1, int(round(seg / cfg.cell_length)))
    step = seg / per
    cells = []
    n_before = int(np.ceil(cfg.margin / step))
    for k in range(-n_before, int(cfg.n_segments) * per + n_before):
        x0 = k * step
        cells.append((x0, x0 + step, 0 <= k < int(cfg.n_segments) * per))
    return cells


def build_street_scene(cfg: MlsConfig | None = None, seed: int = 0) -> StreetScene:
    """The street's labelled meshes (shared by the MLS scan and the spinning-LiDAR frames)."""
    cfg = cfg or MlsConfig()
    rng = M.rng_for(seed, _SCENE)
    b = M.MeshBuilder()
    L, mg = float(cfg.length), float(cfg.margin)
    rh, sw, ch = cfg.road_width / 2, float(cfg.sidewalk_width), float(cfg.curb_height)
    cw = 0.15
    x0, x1 = -mg, L + mg
    xs = np.arange(x0, x1 + 1e-9, 1.0)

    # Road (one surface; markings come from the pattern), curbs, sidewalks.
    ys = np.linspace(-rh, rh, int(round(cfg.road_width / 0.5)) + 1)
    gz = rng.normal(0.0, 0.003, (len(xs), len(ys)))
    v, t = M.heightfield(xs, ys, gz)
    shade = rng.uniform(-10, 10, len(t))[:, None]
    b.add(v, t, ROAD, color=np.clip(np.array([[72.0, 72.0, 75.0]]) + shade, 0, 255), reflectance=0.12,
          pattern=M.ROAD)
    for side in (-1, 1):
        yc = side * rh
        face_v = np.array([[x0, yc, 0.0], [x1, yc, 0.0], [x1, yc, ch], [x0, yc, ch]])
        b.add(face_v, [[0, 1, 2], [0, 2, 3]], CURB, color=(165, 165, 160), reflectance=0.3)
        top_y = np.array([yc, side * (rh + cw)])
        b.add(*M.heightfield(xs, np.sort(top_y), np.full((len(xs), 2), ch)), CURB, color=(170, 170, 165),
              reflectance=0.3)
        far = rh + sw + (0.8 if side < 0 else 0.0)
        walk_y = np.sort(np.array([side * (rh + cw), side * far]))
        nwy = max(2, int(round((far - rh - cw) / 0.5)) + 1)
        v, t = M.heightfield(xs, np.linspace(walk_y[0], walk_y[1], nwy),
                             ch + rng.normal(0.0, 0.002, (len(xs), nwy)))
        shade = rng.uniform(-8, 8, len(t))[:, None]
        b.add(v, t, SIDEWALK, color=np.clip(np.array([[168.0, 163.0, 158.0]]) + shade, 0, 255), reflectance=0.35)
    # Grass front yards on the far side (y > 0), up to behind the facades.
    yard_far = rh + sw + cfg.yard_depth[1] + 1.0
    v, t = M.heightfield(xs, np.array([rh + sw, yard_far]), np.full((len(xs), 2), ch + 0.02))
    b.add(v, t, NATURAL, color=(80, 120, 55), reflectance=0.45)

    # Buildings: a row of boxes on each side.
    for side in (-1, 1):
        x = x0 - 2.0
        while x < x1 + 2.0:
            w = rng.uniform(*cfg.building_width)
            setback = rng.uniform(0.0, 0.6) if side < 0 else rng.uniform(*cfg.yard_depth)
            front = rh + sw + setback
            depth = 10.0
            ya, yb = sorted((side * front, side * (front + depth)))
            height = rng.uniform(*cfg.building_height)
            corners = np.array([[x, ya], [x + w, ya], [x + w, yb], [x, yb]])
            colour = _FACADE_COLOURS[rng.integers(len(_FACADE_COLOURS))] + rng.uniform(-15, 15, 3)
            colour = np.clip(colour, 0, 255)
            refl = rng.uniform(0.25, 0.5)
            b.add(*M.walls(corners, ch - 0.2, height), BUILDING, color=colour, reflectance=refl, pattern=M.FACADE)
            b.add(*M.fan(np.column_stack([corners, np.full(4, height)])), BUILDING, color=colour * 0.8,
                  reflectance=refl)
            x += w

    wire_posts: list[tuple[float, float, float]] = []   # (x, y, top z) of utility poles
    cells = _cells(cfg)
    util_every = max(2, int(round(30.0 / (cells[0][1] - cells[0][0]))))
    util_phase = int(rng.integers(util_every))
    car_cells = int(np.ceil(5.4 / (cells[0][1] - cells[0][0])))
    y_pole = -(rh + 0.5)
    for k, (c0, c1, inside) in enumerate(cells):
        clen = c1 - c0
        at = lambda lo, hi: c0 + clen * rng.uniform(lo, hi)  # noqa: E731
        # -- near side (y < 0): a pole, a tree, a parked car, maybe clutter
        xp = at(0.1, 0.3)
        if k % util_every == util_phase:
            h = rng.uniform(9.0, 10.5)
            b.add(*M.tubes([[xp, y_pole, ch - 0.3]], [[xp, y_pole, h]], 0.14, sides=10), POLE,
                  color=(110, 90, 70), reflectance=0.3)
            b.add(*M.box((xp, y_pole, h - 0.3), (0.1, 1.6, 0.1)), POLE, color=(100, 85, 65), reflectance=0.3)
            wire_posts.append((xp, y_pole, h))
        elif rng.random() < 0.6:  # street light
            h = rng.uniform(6.5, 8.0)
            b.add(*M.tubes([[xp, y_pole, ch - 0.3]], [[xp, y_pole, h]], 0.1, sides=10), POLE,
                  color=(90, 95, 100), reflectance=0.4)
            b.add(*M.tubes([[xp, y_pole, h - 0.2]], [[xp, y_pole + 1.8, h + 0.2]], 0.05, sides=6), POLE,
                  color=(90, 95, 100), reflectance=0.4)
            b.add(*M.box((xp, y_pole + 1.9, h + 0.1), (0.35, 0.7, 0.15)), POLE, color=(70, 70, 75),
                  reflectance=0.4)
        else:  # sign post
            h = rng.uniform(2.6, 3.2)
            b.add(*M.tubes([[xp, y_pole, ch - 0.3]], [[xp, y_pole, h]], 0.04, sides=8), POLE,
                  color=(150, 150, 150), reflectance=0.5)
            b.add(*M.box((xp - 0.03, y_pole, h - 0.35), (0.02, 0.6, 0.6)), POLE, color=(200, 30, 30),
                  reflectance=0.9)
        if inside or rng.random() < 0.7:
            xt = at(0.55, 0.85)
            yt = -(rh + 1.9) + rng.normal(0, 0.1)
            base_h = rng.uniform(2.4, 3.4)
            r = rng.uniform(1.5, 2.3)
            rz = rng.uniform(1.3, 2.0)
            cz = ch + base_h + rz * 0.8
            inst = b.new_instance()
            b.add(*M.tubes([[xt, yt, ch - 0.3]], [[xt, yt, cz]], rng.uniform(0.1, 0.18), sides=10), NATURAL,
                  color=(90, 70, 50), reflectance=0.35, instance=inst)
            b.add(*M.crown(rng, (xt, yt, cz), (r, r * rng.uniform(0.85, 1.15), rz), cfg.leaf_density, 0.12),
                  NATURAL, color=(60, 110 + rng.uniform(-20, 20), 45), reflectance=0.5, kind=M.FOLIAGE,
                  instance=inst)
        # parked cars: one slot per `car_cells` cells (a slot holds a car even when cells are short)
        if k % car_cells == 0:
            s0, s1 = c0, c0 + car_cells * clen
            for side in (-1, 1):
                if not (inside and side < 0) and rng.random() > 0.7:
                    continue
                _car(b, rng, (s0 + s1) / 2 + rng.uniform(-0.3, 0.3), side * (rh - 1.0) + rng.normal(0, 0.02),
                     0.0 if side < 0 else np.pi)
        if inside or rng.random() < 0.4:  # tall enough to show above a parked car
            _clutter(b, rng, at(0.35, 0.5), -(rh + sw - 0.5), ch, tall=True)
        # -- far side (y > 0): clutter on the sidewalk, a fence, a bush in the yard
        if inside or rng.random() < 0.6:
            _clutter(b, rng, at(0.2, 0.8), rh + 0.9, ch)
        if inside or rng.random() < 0.7:
            _fence(b, rng, c0 + 0.1 * clen, c1 - 0.1 * clen, rh + sw + 0.15, ch)
        if rng.random() < 0.7:
            rb = rng.uniform(0.5, 0.8)
            yb_ = rh + sw + 0.3 + rb + rng.uniform(0, 0.4)
            b.add(*M.crown(rng, (at(0.2, 0.8), yb_, ch + rb * 0.7), (rb, rb, rb * 0.8), 2.5, 0.1), NATURAL,
                  color=(50, 100, 40), reflectance=0.5, kind=M.FOLIAGE)

    # Overhead utility lines: four wires strung along the utility poles, to the model's ends.
    posts = sorted(wire_posts)
    if posts:
        xs_w = [x0] + [p[0] for p in posts] + [x1]
        tops = [posts[0][2]] + [p[2] for p in posts] + [posts[-1][2]]
        for dy, dz in ((-0.7, -0.25), (0.7, -0.25), (0.0, 0.05), (0.25, -2.0)):
            for (xa, za), (xb, zb) in zip(zip(xs_w[:-1], tops[:-1]), zip(xs_w[1:], tops[1:])):
                pa_ = np.array([xa, y_pole + dy, za + dz])
                pb_ = np.array([xb, y_pole + dy, zb + dz])
                pts = M.catenary(pa_, pb_, sag=0.015 * (xb - xa), step=1.0)
                v, t, axis = M.tube_polyline(pts, cfg.wire_radius, sides=6)
                b.add(v, t, UTILITY, color=(40, 40, 40), reflectance=0.2, kind=M.WIRE, axis=axis)

    edges = np.linspace(0.0, L, int(cfg.n_segments) + 1)
    return StreetScene(cfg=cfg, seed=int(seed), mesh=b.build(), road_half=rh, segment_edges=edges)


def _car(b: M.MeshBuilder, rng: np.random.Generator, x: float, y: float, yaw: float) -> None:
    length, wid, hgt = rng.uniform(3.9, 4.8), rng.uniform(1.65, 1.85), rng.uniform(1.35, 1.6)
    prof = np.array([[0.0, 0.2], [1.0, 0.2], [1.0, 0.55], [0.97, 0.62], [0.78, 0.66], [0.62, 1.0],
                     [0.30, 1.0], [0.15, 0.65], [0.0, 0.6]]) * [length, hgt] - [length / 2, 0]
    v, t = M.extrude_profile(prof, -wid / 2, wid / 2)
    wx = np.array([-0.32, 0.32, -0.32, 0.32]) * length
    wy = np.array([-1, -1, 1, 1]) * (wid / 2 - 0.12)
    p0 = np.column_stack([wx, wy - 0.11, np.full(4, 0.32)])
    p1 = np.column_stack([wx, wy + 0.11, np.full(4, 0.32)])
    vw, tw = M.tubes(p0, p1, 0.32, sides=12)
    inst = b.new_instance()
    colour = _CAR_COLOURS[rng.integers(len(_CAR_COLOURS))]
    b.add(place(v, yaw, (x, y, 0.0)), t, CAR, color=colour, reflectance=rng.uniform(0.2, 0.7), instance=inst)
    b.add(place(vw, yaw, (x, y, 0.0)), tw, CAR, color=(25, 25, 25), reflectance=0.08, instance=inst)


def _fence(b: M.MeshBuilder, rng: np.random.Generator, xa: float, xb: float, y: float, z0: float) -> None:
    """A picket fence from xa to xb along y = const: posts, two rails, pickets."""
    h = rng.uniform(0.9, 1.4)
    colour = _FENCE_COLOURS[rng.integers(len(_FENCE_COLOURS))]
    posts = np.arange(xa, xb + 1e-6, 2.0)
    pc = np.column_stack([posts, np.full(len(posts), y), np.full(len(posts), z0 + h / 2)])
    parts = [M.boxes(pc, (0.08, 0.08, h))]
    rails = np.array([[(xa + xb) / 2, y + 0.05, z0 + 0.2], [(xa + xb) / 2, y + 0.05, z0 + h - 0.15]])
    parts.append(M.boxes(rails, (xb - xa, 0.03, 0.07)))
    pick = np.arange(xa + 0.075, xb, rng.uniform(0.12, 0.2))
    pk = np.column_stack([pick, np.full(len(pick), y + 0.085), np.full(len(pick), z0 + (h - 0.05) / 2)])
    parts.append(M.boxes(pk, (0.05, 0.02, h - 0.05)))
    for v, t in parts:
        b.add(v, t, FENCE, color=colour, reflectance=0.4)


def _clutter(b: M.MeshBuilder, rng: np.random.Generator, x: float, y: float, z0: float,
             tall: bool = False) -> None:
    """An unclassified object: bin, bench, hydrant, utility box or (tall) a standing person."""
    kind = (0, 3, 4)[rng.integers(3)] if tall else rng.integers(5)
    if kind == 4:
        b.add(*M.tubes([[x, y, z0]], [[x, y, z0 + 1.45]], rng.uniform(0.17, 0.22), sides=10), UNCLASSIFIED,
              color=tuple(rng.integers(20, 200, 3)), reflectance=0.35)
        b.add(*M.box((x, y, z0 + 1.6), (0.2, 0.2, 0.25)), UNCLASSIFIED, color=(200, 160, 130), reflectance=0.4)
    elif kind == 0:
        b.add(*M.box((x, y, z0 + 0.5), (0.6, 0.6, 1.0)), UNCLASSIFIED, color=(40, 70, 50), reflectance=0.3)
    elif kind == 1:
        b.add(*M.box((x, y, z0 + 0.45), (1.8, 0.45, 0.06)), UNCLASSIFIED, color=(110, 80, 50), reflectance=0.35)
        b.add(*M.box((x, y + np.sign(y) * 0.22, z0 + 0.7), (1.8, 0.05, 0.4)), UNCLASSIFIED, color=(110, 80, 50),
              reflectance=0.35)
        b.add(*M.boxes([[x - 0.8, y, z0 + 0.22], [x + 0.8, y, z0 + 0.22]], (0.06, 0.4, 0.45)), UNCLASSIFIED,
              color=(50, 50, 50), reflectance=0.3)
    elif kind == 2:
        b.add(*M.tubes([[x, y, z0]], [[x, y, z0 + 0.7]], 0.13, sides=10), UNCLASSIFIED, color=(190, 30, 30),
              reflectance=0.6)
    else:
        b.add(*M.box((x, y, z0 + 0.6), (0.5, 0.4, 1.2)), UNCLASSIFIED, color=(120, 125, 120), reflectance=0.4)


# ----------------------------------------------------------------------------- scan

def profile_plan(cfg: MlsConfig) -> dict:
    """Profile spacing and angular step that give `cfg.density` in the band (see module docstring)."""
    a = cfg.speed / cfg.profile_rate
    h, band = cfg.scanner_height, cfg.density_band
    step = np.arctan(band / h) / (band * cfg.density * a)
    n = int(round(2 * np.pi / step))
    return {"profile_spacing": a, "points_per_profile": n, "angular_step": 2 * np.pi / n}


def scan_mls(scene: StreetScene, rng: np.random.Generator) -> dict:
    """Profile-scan the street's written stretch: point arrays in local coordinates, time order."""
    cfg = scene.cfg
    plan = profile_plan(cfg)
    a, n, step = plan["profile_spacing"], plan["points_per_profile"], plan["angular_step"]
    n_prof = int(np.floor(cfg.length / a))
    times = (np.arange(n_prof) + 0.5) / cfg.profile_rate
    px = cfg.speed * times
    centre = scene.track(px, cfg.scanner_height) + rng.normal(0.0, 0.002, (n_prof, 3))
    phase = rng.uniform(0.0, step, n_prof)
    caster = M.Raycaster(scene.mesh)
    mesh = scene.mesh
    out = {k: [] for k in ("xyz", "face", "time", "angle", "range", "cos")}
    chunk = max(1, (1 << 20) // n)
    for s in range(0, n_prof, chunk):
        e = min(n_prof, s + chunk)
        phi = -np.pi + phase[s:e, None] + step * np.arange(n)[None, :]       # from nadir, + towards +y
        d = np.stack([np.zeros_like(phi), np.sin(phi), -np.cos(phi)], axis=-1).reshape(-1, 3)
        o = np.repeat(centre[s:e], n, axis=0)
        hits = caster.cast(o, d)
        ok = hits.hit & (hits.t <= cfg.max_range)
        t, face = hits.t[ok], hits.face[ok]
        dd, oo = d[ok], o[ok]
        exact = oo + dd * t[:, None]
        xyz = exact + dd * rng.normal(0.0, cfg.range_noise, len(t))[:, None]
        wire = mesh.kind[face] == M.WIRE
        if wire.any():
            xyz[wire] = M.snap_to_axis(exact[wire], mesh.axis[face[wire]]) + rng.normal(
                0.0, cfg.range_noise, (int(wire.sum()), 3))
        tt = np.broadcast_to(times[s:e, None] + (np.arange(n)[None, :] + 0.5) / (n * cfg.profile_rate),
                             phi.shape).reshape(-1)[ok]
        out["xyz"].append(xyz)
        out["face"].append(face)
        out["time"].append(tt)
        out["angle"].append(np.degrees(phi.reshape(-1)[ok]))
        out["range"].append(t)
        out["cos"].append(M.incidence_cosine(dd, hits.normal[ok]))
    return {k: np.concatenate(v) for k, v in out.items()}


def generate_mls(cfg: MlsConfig | None = None, seed: int = 0, out_dir: str | Path = ".") -> list[Path]:
    """Write L001.ply .. L00n.ply (Toronto-3D fields), consecutive stretches of the track."""
    from pcss.io.canonical import make_table

    cfg = cfg or MlsConfig()
    out_dir = Path(out_dir)
    scene = build_street_scene(cfg, seed)
    rng = M.rng_for(seed, _SCAN)
    pts = scan_mls(scene, rng)
    xyz = pts["xyz"]
    label, rgb, refl = scene.surface(pts["face"], xyz, rng)
    intensity = 255.0 * refl * (0.35 + 0.65 * pts["cos"]) * np.clip(8.0 / np.maximum(pts["range"], 1.0), 0.3, 1.5)
    intensity = np.clip(np.round(intensity * (1.0 + rng.normal(0.0, 0.05, len(refl)))), 0, 255)
    origin = np.asarray(cfg.origin, float)
    edges = scene.segment_edges
    written = []
    for k, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        m = (xyz[:, 0] >= lo) & (xyz[:, 0] < hi)
        table = make_table({
            "x": xyz[m, 0] + origin[0], "y": xyz[m, 1] + origin[1], "z": xyz[m, 2] + origin[2],
            "red": rgb[m, 0].astype(np.uint16), "green": rgb[m, 1].astype(np.uint16),
            "blue": rgb[m, 2].astype(np.uint16),
            "scalar_Intensity": intensity[m].astype(np.float32),
            "scalar_GPSTime": (cfg.gps_time_start + pts["time"][m]).astype(np.float32),
            "scalar_ScanAngleRank": np.round(pts["angle"][m]).astype(np.float32),
            "scalar_Label": label[m].astype(np.float32),
        }, {"dataset": "synthetic_mls", "unit": "m", "class_names": class_names(MLS_CLASSES),
            "synthetic": {"seed": int(seed), "segment": k + 1, "x_range": [float(lo + origin[0]), float(hi + origin[0])],
                          "track_y": float(cfg.track_offset + origin[1]), "density_band_m": float(cfg.density_band),
                          "density_per_m2": float(cfg.density)}})
        written.append(write_table(table, out_dir / f"L{k + 1:03d}.ply", pcss_comments=False))  # like a CloudCompare export
        log.info("synthetic MLS: L%03d, %d points", k + 1, table.num_rows)
    return written
