"""Features of shapes whose answer is known: planes, lines, balls, walls, lattices."""

import math

import numpy as np
import pytest

from pcss.features import compute_features

EIGEN_ONLY = ["planarity", "linearity", "sphericity", "verticality", "surface_variation",
              "anisotropy", "omnivariance", "eigenentropy", "sum_of_eigenvalues"]


def _interior(xyz, lo, hi):
    return np.all((xyz >= lo) & (xyz <= hi), axis=1)


def _lattice_plane(spacing=1 / 16, size=8.0):
    g = np.arange(0, size + 1e-9, spacing)
    x, y = np.meshgrid(g, g, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])


def test_horizontal_plane():
    xyz = _lattice_plane()
    out = compute_features(xyz, "r0.5-1", EIGEN_ONLY + ["roughness", "height_difference"])
    core = _interior(xyz, [1.5, 1.5, -1], [6.5, 6.5, 1])
    for s in ("r0.5", "r1"):
        # a square lattice in a disc: l1 = l2 by symmetry, l3 = 0
        np.testing.assert_allclose(out[f"planarity_{s}"][core], 1, atol=1e-6)
        np.testing.assert_allclose(out[f"linearity_{s}"][core], 0, atol=1e-6)
        np.testing.assert_allclose(out[f"sphericity_{s}"][core], 0, atol=1e-6)
        np.testing.assert_allclose(out[f"surface_variation_{s}"][core], 0, atol=1e-6)
        np.testing.assert_allclose(out[f"verticality_{s}"][core], 0, atol=1e-6)
        np.testing.assert_allclose(out[f"roughness_{s}"][core], 0, atol=1e-9)
        np.testing.assert_allclose(out[f"height_difference_{s}"][core], 0, atol=0)
        np.testing.assert_allclose(out[f"omnivariance_{s}"][core], 0, atol=1e-4)
        # a uniform disc of radius r has l1 = l2 = r^2 / 4: entropy of (1/2, 1/2, 0) = ln 2
        np.testing.assert_allclose(out[f"eigenentropy_{s}"][core], math.log(2), atol=0.05)


def test_line_and_pole():
    t = np.arange(0, 20, 0.125)
    line = np.column_stack([t, 0.3 * t, np.full_like(t, 5.0)])
    out = compute_features(line, "r0.5", EIGEN_ONLY)
    core = (t > 1) & (t < 19)
    np.testing.assert_allclose(out["linearity_r0.5"][core], 1, atol=1e-9)
    np.testing.assert_allclose(out["planarity_r0.5"][core], 0, atol=1e-9)
    np.testing.assert_allclose(out["anisotropy_r0.5"][core], 1, atol=1e-9)
    # a vertical pole: any normal is horizontal, so verticality is 1; height difference 2 r
    pole = np.column_stack([np.zeros_like(t), np.zeros_like(t), t])
    out = compute_features(pole, "r0.5", ["linearity", "verticality", "height_difference"])
    np.testing.assert_allclose(out["linearity_r0.5"][core], 1, atol=1e-9)
    np.testing.assert_allclose(out["verticality_r0.5"][core], 1, atol=1e-9)
    np.testing.assert_array_equal(out["height_difference_r0.5"][core], 1.0)


def test_isotropic_ball_is_spherical():
    rng = np.random.default_rng(1)
    xyz = rng.uniform(0, 4, (40000, 3))
    out = compute_features(xyz, "r0.5-1", ["sphericity", "linearity", "planarity",
                                           "eigenentropy", "omnivariance"])
    core = _interior(xyz, [1.2] * 3, [2.8] * 3)
    assert np.median(out["sphericity_r1"][core]) > 0.85
    assert np.all(out["sphericity_r1"][core] > 0.7)
    assert np.all(out["linearity_r1"][core] < 0.2) and np.all(out["planarity_r1"][core] < 0.2)
    # equal eigenvalues: entropy ln 3, omnivariance 1/3
    np.testing.assert_allclose(np.median(out["eigenentropy_r1"][core]), math.log(3), atol=0.01)
    np.testing.assert_allclose(np.median(out["omnivariance_r1"][core]), 1 / 3, atol=0.01)


def test_random_plane_is_planar_on_average():
    rng = np.random.default_rng(0)
    n = 20000
    xyz = np.column_stack([rng.uniform(0, 10, n), rng.uniform(0, 10, n), np.zeros(n)])
    out = compute_features(xyz, "r1", ["planarity", "sphericity", "verticality"])
    core = _interior(xyz, [1.5, 1.5, -1], [8.5, 8.5, 1])
    assert np.mean(out["planarity_r1"][core]) > 0.9
    np.testing.assert_allclose(out["sphericity_r1"][core], 0, atol=1e-6)
    np.testing.assert_allclose(out["verticality_r1"][core], 0, atol=1e-6)


def test_vertical_wall_has_verticality_one():
    rng = np.random.default_rng(2)
    n = 20000
    wall = np.column_stack([np.full(n, 3.0), rng.uniform(0, 10, n), rng.uniform(0, 10, n)])
    out = compute_features(wall, "r0.5", ["verticality", "planarity", "normal_angle"],
                           sensor_origin=(0.0, 5.0, 5.0))
    core = _interior(wall, [0, 1, 1], [5, 9, 9])
    np.testing.assert_allclose(out["verticality_r0.5"][core], 1, atol=1e-9)
    assert np.mean(out["planarity_r0.5"][core]) > 0.8   # ~40 random points per disc
    # the viewing ray from (0, 5, 5) to (3, y, z) against the wall's normal (1, 0, 0)
    ray = wall[core] - [0.0, 5.0, 5.0]
    angle = np.arccos(np.abs(ray[:, 0]) / np.linalg.norm(ray, axis=1))
    np.testing.assert_allclose(out["normal_angle_r0.5"][core], angle, atol=1e-6)


def test_lattice_counts_and_volume_density():
    """A cubic lattice of spacing 1/8 m: a 0.5 m sphere holds the 257 lattice points with
    i^2 + j^2 + k^2 <= 16 (exact in binary), so the density is 257 / (4/3 pi 0.5^3)."""
    g = np.arange(0, 3.01, 0.125)
    xyz = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    out = compute_features(xyz, "r0.5", ["volume_density", "height_difference", "sphericity"])
    core = _interior(xyz, [0.5] * 3, [2.5] * 3)
    ijk = np.arange(-4, 5)
    expected = int(np.sum(np.add.outer(np.add.outer(ijk ** 2, ijk ** 2), ijk ** 2) <= 16))
    assert expected == 257
    assert np.all(out["neighbours_r0.5"][core] == expected)
    density = expected / (4 / 3 * math.pi * 0.5 ** 3)
    np.testing.assert_allclose(out["volume_density_r0.5"][core], density, rtol=1e-6)
    assert abs(density - 1 / 0.125 ** 3) / (1 / 0.125 ** 3) < 0.05
    np.testing.assert_array_equal(out["height_difference_r0.5"][core], 1.0)
    np.testing.assert_allclose(out["sphericity_r0.5"][core], 1, atol=1e-9)


def test_few_neighbours_give_nan_and_counts_never_zero():
    # three isolated clusters: 1 point, 3 points (a triangle), 4 points (a tetrahedron)
    xyz = np.array([[0, 0, 0],
                    [10, 0, 0], [10.1, 0, 0], [10, 0.1, 0],
                    [20, 0, 0], [20.1, 0, 0], [20, 0.1, 0], [20, 0, 0.1]], float)
    out = compute_features(xyz, "r0.5")
    np.testing.assert_array_equal(out["neighbours_r0.5"], [1, 3, 3, 3, 4, 4, 4, 4])
    assert out["neighbours_r0.5"].dtype == np.int32
    single, triangle, tetra = 0, slice(1, 4), slice(4, 8)
    for name in ("planarity", "verticality", "sum_of_eigenvalues", "eigenentropy",
                 "normal_change_rate"):
        assert np.isnan(out[f"{name}_r0.5"][single])
        assert np.all(np.isfinite(out[f"{name}_r0.5"][triangle]))
    np.testing.assert_allclose(out["sphericity_r0.5"][triangle], 0, atol=1e-7)
    assert np.isnan(out["height_difference_r0.5"][single])
    np.testing.assert_array_equal(out["height_difference_r0.5"][triangle], 0)
    assert np.all(np.isnan(out["roughness_r0.5"][:4]))
    assert np.all(np.isfinite(out["roughness_r0.5"][tetra]))
    # the lone point still has a density: itself in the sphere
    np.testing.assert_allclose(out["volume_density_r0.5"][single], 1 / (4 / 3 * math.pi / 8))
    np.testing.assert_array_equal(out["height"], xyz[:, 2].astype(np.float32))


def test_coincident_points_are_nan_not_zero():
    xyz = np.zeros((5, 3))
    out = compute_features(xyz, "r1", ["planarity", "verticality", "roughness", "sphericity"])
    for name in ("planarity", "verticality", "roughness", "sphericity"):
        assert np.all(np.isnan(out[f"{name}_r1"])), name
    np.testing.assert_array_equal(out["neighbours_r1"], 5)


def test_roughness_is_distance_to_the_others_plane():
    rng = np.random.default_rng(3)
    xyz = np.column_stack([rng.uniform(0, 1, 200), rng.uniform(0, 1, 200), np.zeros(200)])
    xyz = np.vstack([xyz, [0.5, 0.5, 0.2]])            # one point 0.2 m above the plane
    out = compute_features(xyz, "r5", ["roughness"])
    np.testing.assert_allclose(out["roughness_r5"][-1], 0.2, rtol=1e-6)
    # the others see a plane tilted by that one point: small but not zero
    assert np.all(out["roughness_r5"][:-1] < 0.01)


@pytest.mark.parametrize("spec", ["k10-d0.5", "m10-d0.01"])
def test_count_specs_on_a_line(spec):
    t = np.arange(0, 5, 0.01)
    xyz = np.column_stack([t, np.zeros_like(t), np.zeros_like(t)])
    out = compute_features(xyz, spec, ["linearity", "volume_density"])
    col = spec.split("-")[0]
    assert np.all(out[f"neighbours_{col}"] >= 10)
    core = (t > 0.2) & (t < 4.8)
    np.testing.assert_allclose(out[f"linearity_{col}"][core], 1, atol=1e-9)
