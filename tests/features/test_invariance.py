"""Point order, a UTM-sized translation and query masks do not change the answers."""

import numpy as np
import pytest

from pcss.features import compute_features
from pcss.features.registry import GEOMETRIC

FEATURES = list(GEOMETRIC) + ["eigenvalue_3"]
SPECS = ["r0.5-1-2", "k30-d0.5", "m40-d0.3"]


@pytest.fixture(scope="module")
def cloud():
    rng = np.random.default_rng(5)
    ground = np.column_stack([rng.uniform(0, 12, 6000), rng.uniform(0, 12, 6000),
                              rng.normal(0, 0.02, 6000)])
    wall = np.column_stack([np.full(2000, 6.0) + rng.normal(0, 0.01, 2000),
                            rng.uniform(0, 12, 2000), rng.uniform(0, 4, 2000)])
    tree = rng.normal([3, 9, 3], 0.7, (2000, 3))
    return np.vstack([ground, wall, tree])


def _assert_same(a, b, atol=1e-6, rtol=1e-5):
    assert a.keys() == b.keys()
    for k in a:
        if k.startswith("neighbours_"):
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        else:
            tol = 1e-5 if k.startswith("omnivariance") else atol
            np.testing.assert_allclose(a[k], b[k], rtol=rtol, atol=tol, err_msg=k)


@pytest.mark.parametrize("spec", SPECS)
def test_point_order_does_not_matter(cloud, spec):
    perm = np.random.default_rng(0).permutation(len(cloud))
    a = compute_features(cloud, spec, FEATURES)
    b = compute_features(cloud[perm], spec, FEATURES)
    inv = np.argsort(perm)
    _assert_same(a, {k: v[inv] for k, v in b.items()})


@pytest.mark.parametrize("spec", SPECS)
def test_utm_translation_does_not_matter(cloud, spec):
    shift = np.array([500000.0, 5000000.0, 0.0])
    a = compute_features(cloud, spec, FEATURES)
    b = compute_features(cloud + shift, spec, FEATURES)
    _assert_same(a, b)


@pytest.mark.parametrize("spec", SPECS)
def test_query_mask_equals_full_computation_on_the_subset(cloud, spec):
    mask = np.zeros(len(cloud), bool)
    mask[np.random.default_rng(1).choice(len(cloud), 1500, replace=False)] = True
    mask[:50] = True
    full = compute_features(cloud, spec, FEATURES)
    part = compute_features(cloud, spec, FEATURES, query_mask=mask)
    assert all(len(v) == mask.sum() for v in part.values())
    _assert_same({k: v[mask] for k, v in full.items()}, part, atol=1e-7, rtol=1e-6)


def test_threads_do_not_change_results(cloud):
    a = compute_features(cloud, "r0.5-1", FEATURES, threads=1)
    b = compute_features(cloud, "r0.5-1", FEATURES, threads=2)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_bad_inputs_are_refused(cloud):
    with pytest.raises(ValueError, match="shape"):
        compute_features(cloud[:, :2], "r1")
    bad = cloud.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        compute_features(bad, "r1")
    with pytest.raises(ValueError, match="query_mask"):
        compute_features(cloud, "r1", query_mask=np.ones(3, bool))
    with pytest.raises(ValueError, match="unknown feature"):
        compute_features(cloud, "r1", ["flatness"])
    with pytest.raises(ValueError, match="neighbourhood"):
        compute_features(cloud, "r1,2")
    with pytest.raises(ValueError, match="no points"):
        compute_features(np.empty((0, 3)), "r1")
