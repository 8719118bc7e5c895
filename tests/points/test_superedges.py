"""Superpoint Graph's superedges and their 13 features (``pcss.points.superedges``), against a
direct computation over the point pairs."""

from __future__ import annotations

import numpy as np
import pytest

from pcss.points.superedges import EDGE_FEATURES, point_pairs, superedges


def _blocks(rng, n=300):
    """Three boxes in a row along x (superpoints 0, 1, 2), touching."""
    xyz = np.concatenate([rng.uniform([x, 0, 0], [x + 1, 1, [0.2, 1.0, 0.5][i]], size=(n, 3))
                          for i, x in enumerate((0.0, 1.0, 2.0))])
    return xyz, np.repeat([0, 1, 2], n)


@pytest.mark.parametrize("adjacency", ["delaunay", "knn"])
def test_neighbouring_blocks_are_joined_both_ways_and_features_are_antisymmetric(adjacency):
    xyz, sp = _blocks(np.random.default_rng(0))
    graph = superedges(xyz, sp, adjacency=adjacency)
    pairs = set(zip(graph.source.tolist(), graph.target.tolist()))
    assert {(0, 1), (1, 0), (1, 2), (2, 1)} <= pairs
    if adjacency == "knn":
        assert (0, 2) not in pairs                       # a metre apart: no 10 nearest neighbours
    assert graph.features.shape == (len(graph.source), len(EDGE_FEATURES)) == (len(pairs), 13)
    index = {pair: e for e, pair in enumerate(zip(graph.source.tolist(), graph.target.tolist()))}
    for (a, b), e in index.items():
        back = graph.features[index[(b, a)]]
        np.testing.assert_allclose(graph.features[e][[0, 1, 2, 6, 7, 8, 9, 10, 11, 12]],
                                   -back[[0, 1, 2, 6, 7, 8, 9, 10, 11, 12]], atol=1e-9)
        np.testing.assert_allclose(graph.features[e][3:6], back[3:6], atol=1e-9)   # deviations
    e01 = graph.features[index[(0, 1)]]
    assert e01[0] > 0 and e01[10] == pytest.approx(1.0, abs=0.05)   # block 1 lies +x of block 0


def test_the_features_equal_a_direct_computation():
    rng = np.random.default_rng(1)
    xyz = rng.uniform(0, 1, size=(60, 3))
    sp = (xyz[:, 0] > 0.5).astype(int) + 2 * (xyz[:, 1] > 0.6)
    graph = superedges(xyz, sp, adjacency="knn", k=6)
    p, q = point_pairs(xyz, "knn", k=6)
    for e, (a, b) in enumerate(zip(graph.source, graph.target)):
        fwd = [(i, j) for i, j in zip(p, q) if sp[i] == a and sp[j] == b]
        fwd += [(j, i) for i, j in zip(p, q) if sp[j] == a and sp[i] == b]
        delta = np.array([xyz[j] - xyz[i] for i, j in fwd])
        np.testing.assert_allclose(graph.features[e, 0:3], delta.mean(axis=0), atol=1e-12)
        np.testing.assert_allclose(graph.features[e, 3:6], delta.std(axis=0), atol=1e-9)
        for k, name in ((6, "length"), (7, "surface"), (8, "volume"), (9, "size")):
            value = getattr(graph, name)
            assert graph.features[e, k] == pytest.approx(np.log(value[a] + 1e-10) - np.log(value[b] + 1e-10))
        np.testing.assert_allclose(graph.features[e, 10:], graph.centroid[b] - graph.centroid[a], atol=1e-12)
    for s in range(4):
        pts = xyz[sp == s]
        lam = np.sort(np.linalg.eigvalsh(np.cov(pts.T, bias=True)))[::-1]
        assert graph.length[s] == pytest.approx(lam[0])
        assert graph.volume[s] == pytest.approx(np.sqrt(lam.prod() + 1e-10))
        assert graph.size[s] == len(pts)


def test_a_point_without_a_superpoint_is_refused():
    xyz, sp = _blocks(np.random.default_rng(2), n=10)
    sp[3] = -1
    with pytest.raises(ValueError, match="buffer"):
        superedges(xyz, sp)
    with pytest.raises(ValueError, match="adjacency"):
        point_pairs(xyz, "voronoi")
