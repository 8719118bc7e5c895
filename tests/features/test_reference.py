"""pcss.features against an independent per-point numpy implementation and jakteristics.

The real Autzen ALS sample (metres, raw State Plane coordinates near 2e5 m): every radius,
a subsample of query points, all points as neighbours.
"""

import numpy as np
import pytest

from pcss.features import compute_features
from pcss.features.registry import GEOMETRIC

RADII = (0.5, 1.0, 1.5, 2.0, 3.0)
ALL = list(GEOMETRIC) + ["eigenvalue_1", "eigenvalue_2", "eigenvalue_3"]
RATIOS = ("eigenentropy", "anisotropy", "planarity", "linearity", "surface_variation",
          "sphericity", "normal_change_rate")
# omnivariance is the cube root of e3: where l3 is 0 up to rounding (eps l1), both sides hold
# cbrt(rounding) ~ 1e-6, so it gets an absolute tolerance of 1e-5
OMNI_ATOL = 1e-5


@pytest.fixture(scope="module")
def autzen_features(autzen_xyz):
    return compute_features(autzen_xyz, "r0.5-1-1.5-2-3", ALL, threads=2)


@pytest.fixture(scope="module")
def query(autzen_xyz):
    return np.sort(np.random.default_rng(7).choice(len(autzen_xyz), 1500, replace=False))


def _close_eigenvalues(ours, ref, l1):
    """Within 1e-6 relative, on a floor of 1e-8 l1 (where l3 ~ 0 both sides round at eps l1)."""
    denom = np.maximum(np.abs(ref), 1e-8 * l1)
    return np.abs(ours - ref) / denom


@pytest.mark.parametrize("radius", RADII)
def test_autzen_matches_numpy_reference(autzen_xyz, autzen_features, query, reference, radius):
    scale = f"r{radius:g}"
    ref = reference.radius(autzen_xyz, radius, query)
    out = {k[: -len(scale) - 1]: v[query] for k, v in autzen_features.items()
           if k.endswith("_" + scale)}
    np.testing.assert_array_equal(out["neighbours"], ref["neighbours"])
    for name in ALL:
        if name == "height":
            continue
        # same NaN pattern: nothing silently zero, nothing silently NaN
        np.testing.assert_array_equal(np.isnan(out[name]), np.isnan(ref[name]), err_msg=name)
    ok = ~np.isnan(ref["eigenvalue_1"])
    assert ok.sum() > 100
    l1 = ref["eigenvalue_1"][ok]
    for k in (1, 2, 3):
        rel = _close_eigenvalues(out[f"eigenvalue_{k}"][ok], ref[f"eigenvalue_{k}"][ok], l1)
        assert rel.max() < 1e-6, (k, rel.max())
    np.testing.assert_allclose(out["sum_of_eigenvalues"][ok], ref["sum_of_eigenvalues"][ok],
                               rtol=1e-6)
    for name in RATIOS:
        np.testing.assert_allclose(out[name][ok], ref[name][ok], rtol=1e-5, atol=1e-6,
                                   err_msg=name)
    np.testing.assert_allclose(out["omnivariance"][ok], ref["omnivariance"][ok], rtol=1e-5,
                               atol=OMNI_ATOL)
    defined = ok & (ref.get("_gap", np.zeros(len(query))) > 1e-3)   # normal well defined
    np.testing.assert_allclose(out["verticality"][defined], ref["verticality"][defined],
                               atol=1e-6)
    rough = ~np.isnan(ref["roughness"])
    np.testing.assert_allclose(out["roughness"][rough], ref["roughness"][rough], rtol=1e-4,
                               atol=1e-6)
    hd = ~np.isnan(ref["height_difference"])
    np.testing.assert_allclose(out["height_difference"][hd], ref["height_difference"][hd],
                               rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(out["volume_density"], ref["volume_density"], rtol=1e-6)


def test_height_is_the_points_own_z(autzen_xyz, autzen_features):
    np.testing.assert_array_equal(autzen_features["height"], autzen_xyz[:, 2].astype(np.float32))


def _cloud(n=4000, seed=11):
    """Clusters of different density, so that some points have fewer than k within d."""
    rng = np.random.default_rng(seed)
    dense = rng.normal([0, 0, 0], [0.4, 0.4, 0.05], (n // 2, 3))
    sparse = rng.uniform([-5, -5, -1], [5, 5, 1], (n // 2, 3))
    return np.vstack([dense, sparse]) + [631000.0, 4833000.0, 120.0]


@pytest.mark.parametrize("k, distance", [(30, 0.5), (100, 0.5), (5, 2.0)])
def test_knn_within_distance_matches_reference(reference, k, distance):
    xyz = _cloud()
    query = np.arange(0, len(xyz), 7)
    ref = reference.knn(xyz, k, distance, query)
    out = compute_features(xyz, f"k{k}-d{distance:g}", ALL)
    col = f"_k{k}"
    np.testing.assert_array_equal(out["neighbours" + col][query], ref["neighbours"])
    assert (ref["neighbours"] == k).any() and np.all(ref["neighbours"] <= k)
    if k >= 30:      # the sparse cluster has fewer than k within d
        assert (ref["neighbours"] < k).any()
    _compare_subset(out, col, ref, query)


@pytest.mark.parametrize("m, distance", [(30, 0.5), (50, 0.2)])
def test_min_count_matches_reference(reference, m, distance):
    xyz = _cloud()
    query = np.arange(0, len(xyz), 7)
    ref = reference.min_count(xyz, m, distance, query)
    out = compute_features(xyz, f"m{m}-d{distance:g}", ALL)
    col = f"_m{m}"
    np.testing.assert_array_equal(out["neighbours" + col][query], ref["neighbours"])
    assert np.all(ref["neighbours"] >= m)
    assert (ref["neighbours"] > m).any()       # the d-sphere alone held more than m
    _compare_subset(out, col, ref, query)


def _compare_subset(out, col, ref, query):
    for name in ("eigenvalue_1", "eigenvalue_2", "eigenvalue_3", "sum_of_eigenvalues"):
        np.testing.assert_allclose(out[name + col][query], ref[name], rtol=1e-6, atol=1e-12,
                                   err_msg=name)
    for name in RATIOS + ("height_difference", "volume_density"):
        np.testing.assert_allclose(out[name + col][query], ref[name], rtol=1e-5, atol=1e-6,
                                   err_msg=name)
    np.testing.assert_allclose(out["omnivariance" + col][query], ref["omnivariance"], rtol=1e-5,
                               atol=OMNI_ATOL)
    rough = ~np.isnan(ref["roughness"])
    np.testing.assert_allclose(out["roughness" + col][query][rough], ref["roughness"][rough],
                               rtol=1e-4, atol=1e-6)


def test_jakteristics_agrees_where_definitions_match(autzen_xyz, autzen_features):
    """jakteristics divides by n - 1, uses raw eigenvalues in omnivariance and eigenentropy,
    and computes n = 2: rescale and compare where n >= 3."""
    jak = pytest.importorskip("jakteristics")
    names = ["eigenvalue_sum", "omnivariance", "eigenentropy", "anisotropy", "planarity",
             "linearity", "surface_variation", "sphericity", "verticality", "number_of_neighbors",
             "eigenvalue1", "eigenvalue2", "eigenvalue3"]
    c = np.ascontiguousarray(autzen_xyz - autzen_xyz.min(axis=0))
    for radius in (1.0, 3.0):
        scale = f"r{radius:g}"
        j = dict(zip(names, jak.compute_features(c, radius, feature_names=names, num_threads=2).T))
        n = autzen_features[f"neighbours_{scale}"]
        np.testing.assert_array_equal(j["number_of_neighbors"], n)
        ok = n >= 3
        f = (n[ok] - 1.0) / n[ok]                                    # n - 1 -> n divisor
        ours = {k: v[ok] for k, v in autzen_features.items() if k.endswith("_" + scale)}
        js = j["eigenvalue_sum"][ok].astype(np.float64)
        np.testing.assert_allclose(ours[f"sum_of_eigenvalues_{scale}"], js * f, rtol=1e-5,
                                   atol=1e-7)
        np.testing.assert_allclose(ours[f"omnivariance_{scale}"], j["omnivariance"][ok] / js,
                                   rtol=1e-4, atol=1e-5)
        lam = np.column_stack([j[f"eigenvalue{k}"][ok] for k in (1, 2, 3)]).astype(np.float64)
        np.testing.assert_allclose(ours[f"eigenvalue_1_{scale}"], lam[:, 0] * f, rtol=1e-5,
                                   atol=1e-7)
        good = lam[:, 2] > 1e-6 * lam[:, 0]        # jakteristics' float32 log of tiny l3
        ent = j["eigenentropy"][ok] / js + np.log(js)
        np.testing.assert_allclose(ours[f"eigenentropy_{scale}"][good], ent[good], rtol=1e-4,
                                   atol=1e-4)
        for name in ("anisotropy", "planarity", "linearity", "surface_variation", "sphericity"):
            np.testing.assert_allclose(ours[f"{name}_{scale}"], j[name][ok], rtol=1e-4,
                                       atol=1e-5, err_msg=name)
        gap = (lam[:, 1] - lam[:, 2]) / lam[:, 0] > 1e-3
        np.testing.assert_allclose(ours[f"verticality_{scale}"][gap], j["verticality"][ok][gap],
                                   atol=1e-4)


def test_dense_cloud_direct_mode_matches_reference(reference):
    """Hundreds of neighbours per point: the kernel accumulates straight from the columns."""
    from pcss.features.compute import search_plan
    from pcss.features.neighbourhoods import Neighbourhood
    rng = np.random.default_rng(3)
    ground = np.column_stack([rng.uniform(0, 4, 16000), rng.uniform(0, 4, 16000),
                              rng.normal(0, 0.01, 16000)])
    wall = np.column_stack([np.full(8000, 2.0) + rng.normal(0, 0.01, 8000),
                            rng.uniform(0, 4, 8000), rng.uniform(0, 2, 8000)])
    xyz = np.vstack([ground, wall]) + [350000.0, 5600000.0, 80.0]
    spec = Neighbourhood.parse("r0.25-0.5")
    assert search_plan(xyz - xyz.min(axis=0), spec)[1]       # direct mode
    out = compute_features(xyz, spec, ALL)
    query = np.arange(0, len(xyz), 97)
    for radius in spec.radii:
        ref = reference.radius(xyz, radius, query)
        col = f"_r{radius:g}"
        np.testing.assert_array_equal(out["neighbours" + col][query], ref["neighbours"])
        _compare_subset(out, col, ref, query)
