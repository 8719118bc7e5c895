"""The registry is complete and its compiled dispatch matches each feature's function."""

import numpy as np

from pcss.features import registry
from pcss.features.kernels import NP, P_L1, P_L2, P_L3, P_N, P_NX, P_NY, P_NZ


def test_every_feature_is_documented():
    names = [f.name for f in registry.FEATURES]
    assert len(names) == len(set(names))
    for f in registry.FEATURES:
        assert f.kind in ("neighbourhood", "point")
        assert f.formula and f.reference and f.unit, f.name
        assert f.min_neighbours >= 1
        assert f.fn is not None
    for name in registry.GEOMETRIC + registry.RANGE_IMAGE:
        assert name in registry.BY_NAME
    assert len(registry.GEOMETRIC) == 14


def test_nan_rules():
    rule = {f.name: f.min_neighbours for f in registry.FEATURES}
    for name in ("planarity", "verticality", "eigenentropy", "omnivariance", "normal_angle"):
        assert rule[name] == 3
    assert rule["roughness"] == 4
    assert rule["height_difference"] == 2
    assert rule["volume_density"] == 1


def test_dispatch_matches_the_registered_functions():
    rng = np.random.default_rng(0)
    for _ in range(50):
        p = rng.uniform(0.01, 2.0, NP)
        p[P_N] = 12
        p[P_L1], p[P_L2], p[P_L3] = np.sort(p[[P_L1, P_L2, P_L3]])[::-1]
        nrm = rng.normal(size=3)
        p[P_NX], p[P_NY], p[P_NZ] = nrm / np.linalg.norm(nrm)
        for i, f in enumerate(registry.NEIGHBOURHOOD):
            assert registry.feature_value(i, p) == f.fn(p), f.name


def test_normal_change_rate_is_surface_variation():
    p = np.zeros(NP)
    p[P_N], p[P_L1], p[P_L2], p[P_L3] = 10, 3.0, 2.0, 0.5
    assert registry.normal_change_rate(p) == registry.surface_variation(p) == 0.5 / 5.5


def test_aliases_and_defaults():
    assert registry.resolve(None) == list(registry.GEOMETRIC)
    assert registry.resolve(["scattering", "planarity", "sphericity"]) == ["sphericity",
                                                                             "planarity"]
    assert registry.resolve("eigenvalue_sum") == ["sum_of_eigenvalues"]
