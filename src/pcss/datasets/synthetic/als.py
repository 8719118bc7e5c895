"""A synthetic airborne (ALS) urban block, written like Dublin City: LAS 1.4 point format 6.

The scene (local metres, x along the street): sloped, undulating terrain; a street along x with
cars; building plots on both sides (flat or gabled roofs, rooftop boxes); street trees and
garden trees (leaf-cloud crowns, trunks with branches); hedges and bushes; a power line of four
wires along the north sidewalk. An aircraft flies parallel strips (along x and, with
``cross_strips``, along y) with a line scanner of ±``max_scan_angle``; the pulses are ray cast
into the scene. Foliage and wires let a pulse go on, giving up to ``max_returns`` returns.

Density: ``density`` is the number of **pulses (= first returns) per m² of ground-plane area**,
averaged over the scene. The strip spacing (from ``strip_overlap``), the scan-line spacing and
the pulses per line are derived from it so that the mean coverage is exact; later returns come
on top (about 10-15 % more points at the defaults).

Wires are far thinner than the laser footprint, so they are modelled as tubes of the footprint's
radius (``footprint_radius``) for the hit test and their points are snapped onto the wire axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import logging
from pathlib import Path

import numpy as np

from pcss.datasets.synthetic import mesh as M
from pcss.datasets.synthetic.common import check_config, class_names, place, write_table

ALS_CLASSES = {2: "ground", 3: "low_vegetation", 5: "tree_crown", 6: "roof", 14: "power_line",
               64: "facade", 65: "tree_trunk", 66: "car"}
GROUND, LOW_VEG, CROWN, ROOF, POWER_LINE, FACADE, TRUNK, CAR = 2, 3, 5, 6, 14, 64, 65, 66
ALS_FILES = ("train", "test_area1", "test_area2")

log = logging.getLogger(__name__)

# Random streams of one seed (independent, so changing the scan keeps the scene).
_SCENE, _SCAN = 1, 2


@dataclass
class AlsConfig:
    """Airborne scene and scan. Lengths in metres, angles in degrees."""

    length: float = 200.0               # scene extent along x (the street)
    width: float = 100.0                # scene extent along y
    density: float = 20.0               # pulses (first returns) per m² of ground-plane area
    altitude: float = 300.0             # flying height above the terrain
    max_scan_angle: float = 20.0        # scan angles within ±this
    strip_overlap: float = 0.5          # fraction of a swath shared by neighbouring strips
    cross_strips: bool = True           # also fly strips along y (facades facing ±x get points)
    speed: float = 60.0                 # aircraft speed, m/s (sets gps_time)
    range_noise: float = 0.02           # sigma of the range error
    attitude_noise: float = 0.003       # sigma of per-pulse pointing jitter
    strip_offset_noise: float = 0.03    # sigma of a per-strip horizontal offset (GNSS error)
    max_returns: int = 4
    return_separation: float = 1.0      # a pulse resolves returns at least this far apart
    footprint_radius: float = 0.15      # effective radius of wires for the hit test
    leaf_density: float = 0.5           # one-sided leaf area per crown volume, m²/m³
    building_height: tuple = (5.0, 18.0)
    tree_height: tuple = (7.0, 14.0)
    slope: tuple = (0.015, -0.008)      # terrain gradient (dz/dx, dz/dy)
    terrain_undulation: float = 0.4     # amplitude of smooth terrain waves
    terrain_roughness: float = 0.03     # sigma of the terrain mesh's vertex noise
    split_fractions: tuple = (0.5, 0.25, 0.25)  # x-extent of train, test_area1, test_area2
    origin: tuple = (316000.0, 234000.0, 12.0)  # projected offset added to local coordinates
    gps_time_start: float = 111_400_000.0       # adjusted standard GPS time of the first pulse

    def __post_init__(self) -> None:
        check_config(self, positive=("length", "width", "density", "altitude", "max_scan_angle", "speed",
                                     "return_separation", "footprint_radius", "max_returns"),
                     non_negative=("range_noise", "attitude_noise", "strip_offset_noise", "leaf_density",
                                   "terrain_undulation", "terrain_roughness", "strip_overlap"),
                     ranges=("building_height", "tree_height"), triples=("origin",))
        from pcss.errors import ConfigError

        if not self.strip_overlap < 0.95:
            raise ConfigError(f"AlsConfig.strip_overlap must be below 0.95, got {self.strip_overlap}")
        if not self.max_scan_angle < 60:
            raise ConfigError(f"AlsConfig.max_scan_angle must be below 60 degrees, got {self.max_scan_angle}")
        fr = self.split_fractions
        if not (isinstance(fr, tuple) and len(fr) == 3 and all(isinstance(v, (int, float)) and v > 0 for v in fr)):
            raise ConfigError(f"AlsConfig.split_fractions must be three positive numbers, got {fr!r}")
        if len(self.slope) != 2:
            raise ConfigError(f"AlsConfig.slope must be two numbers (dz/dx, dz/dy), got {self.slope!r}")


# ----------------------------------------------------------------------------- scene

class Terrain:
    """Analytic terrain height: a plane plus a few smooth random waves."""

    def __init__(self, rng: np.random.Generator, slope, undulation: float, n_waves: int = 4):
        self.slope = np.asarray(slope, float)
        wavelength = rng.uniform(40.0, 150.0, n_waves)
        heading = rng.uniform(0, 2 * np.pi, n_waves)
        self.k = np.column_stack([np.cos(heading), np.sin(heading)]) * (2 * np.pi / wavelength)[:, None]
        self.phase = rng.uniform(0, 2 * np.pi, n_waves)
        self.amp = undulation * rng.uniform(0.3, 1.0, n_waves) / np.sqrt(n_waves)

    def __call__(self, x, y) -> np.ndarray:
        x, y = np.asarray(x, float), np.asarray(y, float)
        z = self.slope[0] * x + self.slope[1] * y
        for (kx, ky), ph, a in zip(self.k, self.phase, self.amp):
            z = z + a * np.sin(kx * x + ky * y + ph)
        return z


@dataclass
class AlsScene:
    mesh: M.Mesh
    terrain: Terrain
    max_height: float = 0.0
    counts: dict = field(default_factory=dict)


def build_als_scene(cfg: AlsConfig, seed: int) -> AlsScene:
    """The labelled meshes of the airborne scene (local coordinates, x along the street)."""
    rng = M.rng_for(seed, _SCENE)
    terrain = Terrain(rng, cfg.slope, cfg.terrain_undulation)
    b = M.MeshBuilder()
    L, W = float(cfg.length), float(cfg.width)
    margin = 15.0
    xs = np.arange(-margin, L + margin + 1e-9, 1.0)
    ys = np.arange(-margin, W + margin + 1e-9, 1.0)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    z = terrain(gx, gy) + rng.normal(0.0, cfg.terrain_roughness, gx.shape)
    b.add(*M.heightfield(xs, ys, z), label=GROUND, reflectance=0.25)

    yc = W / 2
    counts = {"buildings": 0, "trees": 0, "cars": 0}
    tallest = [0.0]

    def tree(x, y, height, radius):
        base = float(terrain(x, y)) - 0.3
        rz = min(height * rng.uniform(0.25, 0.35), radius * rng.uniform(1.0, 1.4))
        cz = base + height - rz
        trunk_r = rng.uniform(0.15, 0.3)
        inst = b.new_instance()
        b.add(*M.tubes([[x, y, base]], [[x, y, cz]], trunk_r, sides=8), label=TRUNK, reflectance=0.3,
              instance=inst)
        nb = 4
        ang = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.arange(nb) / nb
        hb = cz - rz * rng.uniform(0.0, 0.6, nb)
        reach = radius * rng.uniform(0.5, 0.8, nb)
        p0 = np.column_stack([np.full(nb, x), np.full(nb, y), hb])
        p1 = p0 + np.column_stack([reach * np.cos(ang), reach * np.sin(ang), reach * 0.6])
        b.add(*M.tubes(p0, p1, rng.uniform(0.05, 0.09), sides=6), label=TRUNK, reflectance=0.3, instance=inst)
        b.add(*M.crown(rng, (x, y, cz), (radius, radius * rng.uniform(0.85, 1.15), rz), cfg.leaf_density, 0.35),
              label=CROWN, reflectance=0.5, kind=M.FOLIAGE, instance=inst)
        counts["trees"] += 1
        tallest[0] = max(tallest[0], height)

    def bush(x, y, radius):
        base = float(terrain(x, y))
        rz = rng.uniform(0.35, 0.7)
        b.add(*M.crown(rng, (x, y, base + rz * 0.8), (radius, radius * rng.uniform(0.7, 1.3), rz), 2.0, 0.25),
              label=LOW_VEG, reflectance=0.45, kind=M.FOLIAGE)

    def hedge(x0, x1, y, depth, height):
        xm = (x0 + x1) / 2
        base = float(terrain(xm, y))
        b.add(*M.foliage_box(rng, (xm, y, base + height / 2), (x1 - x0, depth, height), 2.5, 0.25),
              label=LOW_VEG, reflectance=0.45, kind=M.FOLIAGE)

    def car(x, y, yaw):
        length, wid, hgt = rng.uniform(3.9, 4.9), rng.uniform(1.65, 1.9), rng.uniform(1.35, 1.6)
        prof = np.array([[0.0, 0.2], [1.0, 0.2], [1.0, 0.55], [0.97, 0.62], [0.78, 0.66], [0.62, 1.0],
                         [0.30, 1.0], [0.15, 0.65], [0.0, 0.6]]) * [length, hgt] - [length / 2, 0]
        v, t = M.extrude_profile(prof, -wid / 2, wid / 2)
        wx = np.array([-0.32, 0.32, -0.32, 0.32]) * length
        wy = np.array([-1, -1, 1, 1]) * (wid / 2 - 0.12)
        p0 = np.column_stack([wx, wy - 0.11, np.full(4, 0.32)])
        p1 = np.column_stack([wx, wy + 0.11, np.full(4, 0.32)])
        vw, tw = M.tubes(p0, p1, 0.32, sides=10)
        base = float(terrain(x, y)) - 0.02
        inst = b.new_instance()
        refl = rng.uniform(0.1, 0.7)
        b.add(place(v, yaw, (x, y, base)), t, label=CAR, reflectance=refl, instance=inst)
        b.add(place(vw, yaw, (x, y, base)), tw, label=CAR, reflectance=0.08, instance=inst)
        counts["cars"] += 1

    def building(x0, x1, y0, y1):
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        hz = terrain(corners[:, 0], corners[:, 1])
        base = float(hz.min()) - 0.5
        eave = float(hz.max()) + rng.uniform(*cfg.building_height)
        roof_refl = rng.uniform(0.15, 0.5)
        wall_refl = rng.uniform(0.25, 0.45)
        kind = rng.choice(3, p=[0.45, 0.35, 0.2])  # flat, gable along x, gable along y
        top = eave
        if kind == 0:
            b.add(*M.walls(corners, base, eave), label=FACADE, reflectance=wall_refl)
            b.add(*M.fan(np.column_stack([corners, np.full(4, eave)])), label=ROOF, reflectance=roof_refl)
            if rng.random() < 0.6 and min(x1 - x0, y1 - y0) > 6:
                sx, sy, sz = rng.uniform(1.5, 3.5), rng.uniform(1.5, 3.5), rng.uniform(1.2, 2.8)
                cx = rng.uniform(x0 + sx / 2 + 0.5, x1 - sx / 2 - 0.5)
                cy = rng.uniform(y0 + sy / 2 + 0.5, y1 - sy / 2 - 0.5)
                b.add(*M.box((cx, cy, eave + sz / 2 - 0.01), (sx, sy, sz), bottom=False), label=ROOF,
                      reflectance=roof_refl * 0.9)
                top = eave + sz
        else:
            # Build with the ridge along local x, then swap axes for a ridge along y.
            along_y = kind == 2
            ax0, ax1, ay0, ay1 = (y0, y1, x0, x1) if along_y else (x0, x1, y0, y1)
            pitch = np.radians(rng.uniform(25, 40))
            half = (ay1 - ay0) / 2
            ridge = eave + half * np.tan(pitch)
            ym = (ay0 + ay1) / 2
            over = 0.3
            wall_v, wall_t = M.walls(np.array([[ax0, ay0], [ax1, ay0], [ax1, ay1], [ax0, ay1]]), base, eave)
            gable_v = np.array([[ax0, ay0, eave], [ax0, ay1, eave], [ax0, ym, ridge],
                                [ax1, ay0, eave], [ax1, ay1, eave], [ax1, ym, ridge]])
            gable_t = np.array([[0, 1, 2], [3, 4, 5]])
            low = eave - over * np.tan(pitch)
            roof_v = np.array([[ax0 - over, ay0 - over, low], [ax1 + over, ay0 - over, low],
                               [ax1 + over, ym, ridge], [ax0 - over, ym, ridge],
                               [ax0 - over, ay1 + over, low], [ax1 + over, ay1 + over, low]])
            roof_t = np.array([[0, 1, 2], [0, 2, 3], [4, 3, 2], [4, 2, 5]])
            if along_y:
                wall_v, gable_v, roof_v = (v[:, [1, 0, 2]] for v in (wall_v, gable_v, roof_v))
            b.add(wall_v, wall_t, label=FACADE, reflectance=wall_refl)
            b.add(gable_v, gable_t, label=FACADE, reflectance=wall_refl)
            b.add(roof_v, roof_t, label=ROOF, reflectance=roof_refl)
            top = ridge
        counts["buildings"] += 1
        tallest[0] = max(tallest[0], top - float(hz.min()))

    # Street: cars in two driving lanes and two parking lanes.
    for lane_y, yaw, p_car, gap in ((yc - 2.0, 0.0, 0.5, (3.0, 14.0)), (yc + 2.0, np.pi, 0.5, (3.0, 14.0)),
                                    (yc - 4.2, 0.0, 0.8, (0.8, 6.0)), (yc + 4.2, np.pi, 0.8, (0.8, 6.0))):
        x = rng.uniform(0.0, 6.0)
        while x < L:
            if rng.random() < p_car:
                car(x, lane_y + rng.normal(0, 0.15), yaw + rng.normal(0, 0.03))
            x += 5.0 + rng.uniform(*gap)

    # Street trees along the south sidewalk.
    x = rng.uniform(2.0, 8.0)
    while x < L:
        tree(x, yc - 7.0 + rng.normal(0, 0.2), rng.uniform(*cfg.tree_height), rng.uniform(2.0, 3.2))
        gap = rng.uniform(9.0, 15.0)
        if rng.random() < 0.8:  # a shrub bed between two street trees
            hedge(x + gap / 2 - 1.5, x + gap / 2 + 1.5, yc - 7.0, 1.0, rng.uniform(0.5, 0.9))
        x += gap

    # Power line along the north sidewalk: four wires sagging between (unmodelled) poles.
    y_line = yc + 7.5
    spans = [-margin]
    while spans[-1] < L + margin:
        spans.append(spans[-1] + rng.uniform(45.0, 60.0))
    for dy, dz in ((-0.7, 10.0), (0.0, 10.6), (0.7, 10.0), (0.0, 12.0)):
        for xa, xb in zip(spans[:-1], spans[1:]):
            pa_ = np.array([xa, y_line + dy, float(terrain(xa, y_line)) + dz])
            pb_ = np.array([xb, y_line + dy, float(terrain(xb, y_line)) + dz])
            pts = M.catenary(pa_, pb_, sag=0.02 * (xb - xa), step=2.0)
            v, t, axis = M.tube_polyline(pts, cfg.footprint_radius, sides=6)
            b.add(v, t, label=POWER_LINE, reflectance=0.2, kind=M.WIRE, axis=axis)

    # Building plots on both sides, with front hedges and back gardens.
    for side in (1, -1):
        near = yc + side * 9.0
        far = W - 1.0 if side == 1 else 1.0
        depth_band = abs(far - near)
        x = -3.0
        while x < L + 3.0:
            w = rng.uniform(12.0, 26.0)
            x0, x1 = x, x + w
            x += w
            if rng.random() < 0.6:
                hedge(x0 + 0.5, x1 - 0.5, near + side * 0.8, rng.uniform(0.6, 0.9), rng.uniform(0.8, 1.5))
            garden_from = 1.5
            if depth_band >= 12.0 and rng.random() < 0.9:
                bw = w - rng.uniform(2.0, 5.0)
                bx0 = x0 + (w - bw) / 2 + rng.uniform(-0.5, 0.5)
                bd = min(rng.uniform(9.0, 16.0), depth_band - 4.0)
                setback = rng.uniform(2.0, max(2.0, min(5.0, depth_band - bd - 1.5)))
                ya, yb = sorted((near + side * setback, near + side * (setback + bd)))
                building(bx0, bx0 + bw, ya, yb)
                garden_from = setback + bd + 1.0
            garden = depth_band - garden_from
            if garden >= 4.0:
                if rng.random() < 0.7:
                    r = rng.uniform(1.8, min(3.5, garden / 2))
                    if w > 2 * r + 1:
                        ty = near + side * (garden_from + rng.uniform(r, garden - r + 1e-6))
                        tree(rng.uniform(x0 + r, x1 - r), ty, rng.uniform(*cfg.tree_height), r)
                for _ in range(rng.integers(0, 3)):
                    rb = rng.uniform(0.6, 1.4)
                    if garden > 2 * rb:
                        bush(rng.uniform(x0 + rb, x1 - rb),
                             near + side * (garden_from + rng.uniform(rb, garden - rb)), rb)

    return AlsScene(mesh=b.build(), terrain=terrain, max_height=tallest[0], counts=counts)


# ----------------------------------------------------------------------------- scan

@dataclass
class Pulses:
    origin: np.ndarray     # (n, 3)
    direction: np.ndarray  # (n, 3) unit
    time: np.ndarray       # (n,) seconds since the first pulse
    angle: np.ndarray      # (n,) scan angle, degrees (positive to the right of the heading)


def scan_plan(cfg: AlsConfig) -> dict:
    """Strip spacing, pulses per scan line and line spacing that give `cfg.density` on average."""
    n_dirs = 2 if cfg.cross_strips else 1
    rho = cfg.density / n_dirs
    theta = np.radians(cfg.max_scan_angle)
    swath = 2 * cfg.altitude * np.tan(theta)
    spacing = swath * (1.0 - cfg.strip_overlap)
    per_line = max(2, int(round(np.sqrt(rho * swath * spacing))))
    line_spacing = per_line / (rho * spacing)   # mean density = per_line / (line_spacing * spacing)
    return {"swath": swath, "strip_spacing": spacing, "per_line": per_line, "line_spacing": line_spacing,
            "directions": ("x", "y")[:n_dirs]}


def _pulses(cfg: AlsConfig, rng: np.random.Generator, z_fly: float, cull: float) -> Pulses:
    plan = scan_plan(cfg)
    L, W = float(cfg.length), float(cfg.width)
    theta = np.radians(cfg.max_scan_angle)
    n = plan["per_line"]
    base_angles = -theta + (np.arange(n) + 0.5) * (2 * theta / n)
    line_rate = cfg.speed / plan["line_spacing"]
    att = np.radians(cfg.attitude_noise)
    out = {k: [] for k in ("origin", "direction", "time", "angle")}
    t0 = 0.0
    strip_no = 0
    for d in plan["directions"]:
        along_len, across_len = (L, W) if d == "x" else (W, L)
        half = plan["swath"] / 2
        centres = np.arange(-half + plan["strip_spacing"] / 2, across_len + half, plan["strip_spacing"])
        for centre in centres:
            heading = 1.0 if strip_no % 2 == 0 else -1.0
            strip_no += 1
            pos = np.arange(-cull, along_len + cull, plan["line_spacing"])
            if heading < 0:
                pos = pos[::-1]
            offset = rng.normal(0.0, cfg.strip_offset_noise, 3)
            a = base_angles[None, :] + rng.normal(0.0, att, (len(pos), n))
            pitch = rng.normal(0.0, att, (len(pos), n))
            along = np.broadcast_to(pos[:, None], a.shape)
            # Nominal ground point; keep only pulses landing near the scene.
            right = -heading if d == "x" else heading   # +scan angle = right of the heading
            across = centre + right * np.tan(a) * cfg.altitude
            keep = (across > -cull) & (across < across_len + cull)
            t = t0 + (np.arange(len(pos))[:, None] + (np.arange(n)[None, :] + 0.5) / n) / line_rate
            ia, ii = np.nonzero(keep)
            a_k, p_k = a[ia, ii], pitch[ia, ii]
            dir_along = np.sin(p_k) * np.cos(a_k)
            dir_across = right * np.sin(a_k)
            dir_down = -np.cos(a_k) * np.cos(p_k)
            org_along = along[ia, ii]
            org_across = np.full(len(ia), centre)
            if d == "x":
                o = np.column_stack([org_along, org_across, np.full(len(ia), z_fly)])
                v = np.column_stack([dir_along, dir_across, dir_down])
            else:
                o = np.column_stack([org_across, org_along, np.full(len(ia), z_fly)])
                v = np.column_stack([dir_across, dir_along, dir_down])
            out["origin"].append(o + offset)
            out["direction"].append(v / np.linalg.norm(v, axis=1, keepdims=True))
            out["time"].append(t[ia, ii])
            out["angle"].append(np.degrees(a_k))
            t0 = t0 + len(pos) / line_rate + 90.0  # turn between strips
    return Pulses(**{k: np.concatenate(v) for k, v in out.items()})


def _returns(cfg: AlsConfig, scene: AlsScene, pulses: Pulses, rng: np.random.Generator) -> dict:
    """Cast pulses, following foliage and wire hits for further returns."""
    mesh = scene.mesh
    caster = M.Raycaster(mesh)
    n = len(pulses.time)
    idx = np.arange(n)
    origin, direction = pulses.origin, pulses.direction
    travelled = np.zeros(n)
    energy = np.ones(n)
    rec = {k: [] for k in ("pulse", "ret", "xyz", "face", "range", "cos", "energy")}
    for ret in range(1, int(cfg.max_returns) + 1):
        hits = caster.cast(origin, direction)
        ok = hits.hit
        if not ok.any():
            break
        idx, origin, direction, travelled, energy = idx[ok], origin[ok], direction[ok], travelled[ok], energy[ok]
        t, face, normal = hits.t[ok], hits.face[ok], hits.normal[ok]
        exact = origin + direction * t[:, None]
        kind = mesh.kind[face]
        share = np.where(kind == M.FOLIAGE, 0.45, np.where(kind == M.WIRE, 0.35, 1.0))
        rng_total = travelled + t
        noisy = exact + direction * rng.normal(0.0, cfg.range_noise, len(t))[:, None]
        wire = kind == M.WIRE
        if wire.any():
            noisy[wire] = M.snap_to_axis(exact[wire], mesh.axis[face[wire]]) + rng.normal(
                0.0, cfg.range_noise, (int(wire.sum()), 3))
        rec["pulse"].append(idx)
        rec["ret"].append(np.full(len(idx), ret, np.int64))
        rec["xyz"].append(noisy)
        rec["face"].append(face)
        rec["range"].append(rng_total)
        rec["cos"].append(M.incidence_cosine(direction, normal))
        rec["energy"].append(energy * share)
        go = kind != M.OPAQUE
        step = cfg.return_separation
        idx, direction = idx[go], direction[go]
        origin = exact[go] + direction * step
        travelled = rng_total[go] + step
        energy = (energy * (1.0 - share))[go]
        if not len(idx):
            break
    return {k: np.concatenate(v) for k, v in rec.items()}


def generate_als(cfg: AlsConfig | None = None, seed: int = 0, out_dir: str | Path = ".") -> list[Path]:
    """Write train.las, test_area1.las, test_area2.las (disjoint x-ranges of one scene)."""
    from pcss.io.canonical import make_table

    cfg = cfg or AlsConfig()
    out_dir = Path(out_dir)
    scene = build_als_scene(cfg, seed)
    rng = M.rng_for(seed, _SCAN)
    L, W = float(cfg.length), float(cfg.width)
    z_fly = float(scene.terrain(L / 2, W / 2)) + cfg.altitude
    cull = 2.0 + (scene.max_height + 3.0) * np.tan(np.radians(cfg.max_scan_angle))
    pulses = _pulses(cfg, rng, z_fly, cull)
    r = _returns(cfg, scene, pulses, rng)

    # number_of_returns counts the pulse's returns before clipping to the scene (as a tile cut does).
    all_counts = np.bincount(r["pulse"], minlength=len(pulses.time))
    # LAS stores millimetres: quantise first so that the region tests hold for the stored values.
    xyz = r["xyz"] = np.round(r["xyz"], 3)
    inside = (xyz[:, 0] >= 0) & (xyz[:, 0] < L) & (xyz[:, 1] >= 0) & (xyz[:, 1] < W)
    r = {k: v[inside] for k, v in r.items()}
    order = np.lexsort((r["ret"], r["pulse"]))
    r = {k: v[order] for k, v in r.items()}
    xyz = r["xyz"]
    mesh = scene.mesh
    face = r["face"]
    intensity = 30000.0 * mesh.reflectance[face] * (0.2 + 0.8 * r["cos"]) * r["energy"] \
        * (cfg.altitude / r["range"]) ** 2 * (1.0 + rng.normal(0.0, 0.05, len(face)))
    intensity = np.clip(np.round(intensity), 0, 65535)
    label = mesh.label[face]
    gps = cfg.gps_time_start + pulses.time[r["pulse"]]
    angle = pulses.angle[r["pulse"]]

    edges = np.concatenate([[0.0], np.cumsum(cfg.split_fractions) / np.sum(cfg.split_fractions) * L])
    edges[-1] = L
    origin = np.asarray(cfg.origin, float)
    written = []
    for name, lo, hi in zip(ALS_FILES, edges[:-1], edges[1:]):
        m = (xyz[:, 0] >= lo) & (xyz[:, 0] < hi)
        table = make_table({
            "x": xyz[m, 0] + origin[0], "y": xyz[m, 1] + origin[1], "z": xyz[m, 2] + origin[2],
            "intensity": intensity[m].astype(np.float32),
            "return_number": r["ret"][m].astype(np.uint8),
            "number_of_returns": all_counts[r["pulse"][m]].astype(np.uint8),
            "gps_time": gps[m],
            "scan_angle": angle[m].astype(np.float32),
            "label": label[m],
        }, {"dataset": "synthetic_als", "unit": "m", "class_names": class_names(ALS_CLASSES),
            "synthetic": {"seed": int(seed), "region": name, "x_range": [float(lo + origin[0]), float(hi + origin[0])],
                          "y_range": [float(origin[1]), float(W + origin[1])],
                          "area_m2": float((hi - lo) * W), "density_per_m2": float(cfg.density)}})
        written.append(write_table(table, out_dir / f"{name}.las", point_format=6, version="1.4"))
        log.info("synthetic ALS: %s, %d points", name, table.num_rows)
    return written
