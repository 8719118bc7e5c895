"""ℓ0 cut pursuit (``pcss.points.cutpursuit``) and its minimum cut (``pcss.points.maxflow``):
the cut against scipy's integer max-flow, the partition against the exact optimum on a chain
(the Potts segmentation by dynamic programming), determinism across thread counts."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_flow

from pcss.points import maxflow
from pcss.points.cutpursuit import CutPursuitConfig, cut_pursuit, energy, undirected_edges


def _random_graph(rng, n, m):
    u = rng.integers(0, n, m)
    v = rng.integers(0, n, m)
    keep = u != v
    return undirected_edges(u[keep], v[keep], np.ones(keep.sum()), n)


def _csr(n, u, v, cap):
    """The whole graph's arcs (one label for all nodes)."""
    return maxflow.csr_within(n, u, v, cap, np.zeros(n, np.int64), np.ones(1, np.bool_), 1.0)


def _cut_cost(side, u, v, cap, source_cap, sink_cap):
    """What a labelling pays: terminal arcs cut, plus each edge with its ends on two sides."""
    return float(source_cap[side == 1].sum() + sink_cap[side == 0].sum()
                 + cap[side[u] != side[v]].sum())


@pytest.mark.parametrize("seed", range(6))
def test_the_minimum_cut_equals_scipys_max_flow(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 300))
    u, v, _ = _random_graph(rng, n, 4 * n)
    cap = rng.integers(1, 20, u.size).astype(float)
    source_cap = np.where(rng.random(n) < 0.3, rng.integers(1, 30, n), 0).astype(float)
    sink_cap = np.where(rng.random(n) < 0.3, rng.integers(1, 30, n), 0).astype(float)
    # scipy: nodes 0..n-1, source n, sink n+1, each edge both ways
    rows = np.concatenate([u, v, np.full(n, n), np.arange(n)])
    cols = np.concatenate([v, u, np.arange(n), np.full(n, n + 1)])
    data = np.concatenate([cap, cap, source_cap, sink_cap]).astype(np.int32)
    graph = csr_matrix((data, (rows, cols)), shape=(n + 2, n + 2))
    expected = maximum_flow(graph, n, n + 1).flow_value
    # pcss: the common part of the two terminal arcs is paid whatever the cut
    first, head, sister, arc_cap = _csr(n, u, v, cap)
    side = np.zeros(n, np.int8)
    flow = maxflow.solve_groups(np.arange(n), np.array([0, n]), first, head, sister, arc_cap,
                                source_cap - sink_cap, side)
    common = np.minimum(source_cap, sink_cap).sum()
    assert flow + common == pytest.approx(expected, abs=1e-9)
    assert _cut_cost(side, u, v, cap, source_cap, sink_cap) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("linked", [False, True])
def test_independent_groups_are_cut_as_if_alone(linked):
    """Five sub-graphs solved at once; ``linked``: edges join them too, left out by their
    labels (as a partition's components are cut)."""
    rng = np.random.default_rng(7)
    parts = []
    for k in range(5):
        n = 60
        u, v, _ = _random_graph(rng, n, 200)
        parts.append((u + 60 * k, v + 60 * k, rng.random(u.size), rng.normal(size=n)))
    u, v, cap, tr = (np.concatenate(x) for x in zip(*parts))
    if linked:
        cross_u, cross_v = rng.integers(0, 300, 400), rng.integers(0, 300, 400)
        keep = cross_u // 60 != cross_v // 60
        u, v = np.concatenate([u, cross_u[keep]]), np.concatenate([v, cross_v[keep]])
        cap = np.concatenate([cap, np.full(keep.sum(), 5.0)])
    first, head, sister, arc_cap = maxflow.csr_within(300, u, v, cap, np.arange(300) // 60, np.ones(5, np.bool_),
                                                      1.0)
    side = np.zeros(300, np.int8)
    total = maxflow.solve_groups(np.arange(300), np.arange(0, 301, 60), first, head, sister,
                                 arc_cap, tr.copy(), side)
    alone = 0.0
    for k, (pu, pv, pc, ptr) in enumerate(parts):
        f, h, s, c = _csr(60, pu - 60 * k, pv - 60 * k, pc)
        one = np.zeros(60, np.int8)
        alone += maxflow.solve_groups(np.arange(60), np.array([0, 60]), f, h, s, c, ptr.copy(), one)
    assert total == pytest.approx(alone, rel=1e-12)


def _potts_optimum(y, w, lam):
    """The exact ℓ0 optimum on a chain: F[j] = min_i F[i] + ½ SSE(y[i:j]) + ½ λ w[i-1] (i > 0)."""
    n = len(y)
    c1 = np.concatenate([np.zeros((1, y.shape[1])), np.cumsum(y, axis=0)])
    c2 = np.concatenate([[0.0], np.cumsum((y ** 2).sum(axis=1))])
    best = np.full(n + 1, np.inf)
    best[0] = 0.0
    for j in range(1, n + 1):
        i = np.arange(j)
        length = j - i
        sse = (c2[j] - c2[i]) - ((c1[j] - c1[i]) ** 2).sum(axis=1) / length
        jump = np.where(i > 0, 0.5 * lam * w[np.maximum(i - 1, 0)], 0.0)
        best[j] = (best[i] + 0.5 * sse + jump).min()
    return best[n]


@pytest.mark.parametrize("seed", range(8))
def test_on_a_chain_the_energy_is_within_2_percent_of_the_exact_optimum(seed):
    rng = np.random.default_rng(seed)
    n, d = 400, int(rng.integers(1, 4))
    cuts = np.sort(rng.choice(np.arange(1, n), size=int(rng.integers(3, 15)), replace=False))
    levels = rng.normal(scale=2.0, size=(len(cuts) + 1, d))
    y = np.repeat(levels, np.diff(np.concatenate([[0], cuts, [n]])), axis=0) + rng.normal(scale=0.5, size=(n, d))
    w = rng.uniform(0.5, 1.5, n - 1)
    lam = float(rng.choice([0.5, 2.0, 8.0]))
    u, v = np.arange(n - 1), np.arange(1, n)
    part = cut_pursuit(y, u, v, w, CutPursuitConfig(reg_strength=lam, seed=seed))
    optimum = _potts_optimum(y, w, lam)
    assert part.energy == pytest.approx(energy(y, u, v, w, part.components, lam)[0])
    # the bar, 2 %. Measured: these 8 signals 1.000-1.011 (worst seed 6); over 40 signals
    # x 3 seeds mean 1.0052, worst 1.024 (lambda 0.5, where the optimum isolates ~150 of 400
    # nodes); pycut-pursuit on the same 40: mean 1.0100, worst 1.0275. Deterministic: the
    # partition does not depend on the thread count (test below).
    assert part.energy <= 1.02 * optimum, (part.energy / optimum, part.n_components)


def _blocks(seed, n_side=40):
    """A grid graph with four constant quadrants and noise."""
    rng = np.random.default_rng(seed)
    ii, jj = np.meshgrid(np.arange(n_side), np.arange(n_side), indexing="ij")
    idx = ii * n_side + jj
    quadrant = (ii >= n_side // 2) * 2 + (jj >= n_side // 2)
    y = np.eye(4)[quadrant.ravel()] + rng.normal(scale=0.2, size=(n_side * n_side, 4))
    u = np.concatenate([idx[:-1, :].ravel(), idx[:, :-1].ravel()])
    v = np.concatenate([idx[1:, :].ravel(), idx[:, 1:].ravel()])
    return y, u, v, np.ones(u.size), quadrant.ravel()


def test_a_grid_of_four_blocks_is_found():
    y, u, v, w, truth = _blocks(0)
    part = cut_pursuit(y, u, v, w, CutPursuitConfig(reg_strength=1.0))
    assert part.n_components == 4
    pairs = set(zip(part.components.tolist(), truth.tolist()))
    assert len(pairs) == 4


def test_the_partition_is_the_same_on_any_thread_count():
    y, u, v, w, _ = _blocks(3)
    y = y + np.random.default_rng(1).normal(scale=0.5, size=y.shape)   # many small pieces
    old = numba.get_num_threads()
    try:
        results = []
        for threads in sorted({1, numba.config.NUMBA_NUM_THREADS}):
            numba.set_num_threads(threads)
            results.append(cut_pursuit(y, u, v, w, CutPursuitConfig(reg_strength=0.3, seed=5)))
    finally:
        numba.set_num_threads(old)
    assert all(np.array_equal(r.components, results[0].components) for r in results)
    assert results[0].n_components > 4


def test_no_edges_or_a_huge_strength_give_the_trivial_partitions():
    y, u, v, w, _ = _blocks(1, n_side=10)
    one = cut_pursuit(y, u, v, w, CutPursuitConfig(reg_strength=1e9))
    assert one.n_components == 1 and one.contour == 0
    none = cut_pursuit(y, u[:0], v[:0], w[:0], CutPursuitConfig(reg_strength=1.0))
    assert none.n_components == len(y) and none.fidelity == 0


def _grid(side):
    idx = np.arange(side * side).reshape(side, side)
    u = np.concatenate([idx[:, :-1].ravel(), idx[:-1, :].ravel()])
    v = np.concatenate([idx[:, 1:].ravel(), idx[1:, :].ravel()])
    return u, v, np.ones(u.size)


def test_pieces_are_connected_bounded_and_stay_in_their_component():
    from pcss.points.cutpursuit import _units, _union_find
    u, v, _ = _grid(60)
    comp = np.where(np.arange(3600) % 60 < 40, 0, 1)              # a 40-wide and a 20-wide band
    size = np.array([500, 500])
    first, head, _, _ = _csr(3600, u, v, np.ones(u.size))
    unit, owner = _units(first, head, comp, size, np.array([True, False]))
    assert (owner[unit] == comp).all()
    assert (unit[comp == 1] == unit[comp == 1][0]).all()           # a closed component stays whole
    pieces = unit[comp == 0]
    counts = np.bincount(pieces)[np.unique(pieces)]
    assert counts.max() <= 500 and len(counts) == -(-2400 // 500)   # balanced: ceil(m / size) pieces
    # each piece is one connected piece of the grid
    assert _union_find(3600, u, v, unit, unit).max() + 1 == owner.size
    again, _ = _units(first, head, comp, size, np.array([True, False]))
    assert (again == unit).all()


@pytest.mark.parametrize("seed", range(3))
def test_a_patch_that_a_whole_split_misses_is_cut_off_in_pieces(seed):
    """A 20 x 20 patch, different in one feature, on a 120 x 120 grid whose other feature is
    noise: the component's 2-means splits the noise (the larger spread over 14,400 nodes), and
    the cut leaves it whole; in four pieces, the patch holds more of its piece's spread than
    the noise does, and is cut off. (Measured: 543 -> 488 after the merge, seeds 0-4.)"""
    from pcss.points.cutpursuit import _merge, _split
    u, v, w = _grid(120)
    rng = np.random.default_rng(seed)
    y = np.zeros((14400, 2))
    y[:, 0] = rng.normal(0.0, 0.25, 14400)
    patch = np.zeros((120, 120), bool)
    patch[65:85, 50:70] = True
    patch = patch.ravel()
    y[patch, 1] = 0.7
    comp = np.zeros(14400, np.int64)
    config = CutPursuitConfig(reg_strength=1.0, min_piece=2000)
    whole, _, _ = _split(y, u, v, w, comp, 1.0, config, 1, np.array([0]))
    assert whole.max() == 0
    pieces, _, _ = _split(y, u, v, w, comp, 1.0, config, 1, np.array([2]))
    merged = _merge(y, u, v, w, pieces, 1.0)
    assert merged.max() == 1 and (merged[patch] != merged[~patch][0]).mean() > 0.95
    assert energy(y, u, v, w, merged, 1.0)[0] < 0.95 * energy(y, u, v, w, whole, 1.0)[0]


def test_swap_rounds_never_raise_the_energy():
    y, u, v, w, _ = _blocks(3)
    base = cut_pursuit(y, u, v, w, CutPursuitConfig(reg_strength=0.5, swap_rounds=0))
    swapped = cut_pursuit(y, u, v, w, CutPursuitConfig(reg_strength=0.5, swap_rounds=3))
    assert swapped.energy <= base.energy + 1e-9
