"""IG and Chi² against tables worked by hand; MDL and equal-frequency bins on tiny inputs;
ReliefF against a brute-force implementation of eq. 4.3 and against skrebate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pcss.selection import (chi2_of_table, chi_squared, discretise, info_gain,
                            information_gain_of_table, mdl_codes, relieff)

# Six points, two classes. "mixed": value 0 holds classes (0, 0, 1), value 1 holds (0, 1, 1).
# "pure": value 0 holds class 0 only, value 1 class 1 only.
TINY = {"mixed": [0, 0, 1, 1, 1, 0], "pure": [0, 0, 1, 1, 1, 0]}
TINY_Y = np.array([0, 0, 1, 1, 0, 1])
TINY["pure"] = [0, 0, 1, 1, 0, 1]


def test_tiny_by_hand():
    # mixed: table [[2, 1], [1, 2]], every expected count 6*3*3/36... = 1.5:
    #   chi2 = 4 * (0.5^2 / 1.5) = 2/3
    #   IG = H(1/2, 1/2) - [1/2 H(2/3, 1/3) + 1/2 H(1/3, 2/3)] = 1 - (log2 3 - 2/3) = 5/3 - log2 3
    # pure: table [[3, 0], [0, 3]]: chi2 = 4 * (1.5^2 / 1.5) = 6 = N; IG = 1 bit.
    ig = info_gain(TINY, TINY_Y, discretisation="unique").scores
    chi = chi_squared(TINY, TINY_Y, discretisation="unique").scores
    assert ig["mixed"] == pytest.approx(5 / 3 - math.log2(3))
    assert chi["mixed"] == pytest.approx(2 / 3)
    assert ig["pure"] == pytest.approx(1.0)
    assert chi["pure"] == pytest.approx(6.0)


def test_three_class_table_by_hand():
    # Rows are bins, columns classes; N = 10, column totals (4, 3, 3), row totals (5, 5).
    table = np.array([[4, 1, 0], [0, 2, 3]])
    # Expected: row 5 * col / 10 = [[2, 1.5, 1.5], [2, 1.5, 1.5]].
    chi = (2**2 / 2 + 0.5**2 / 1.5 + 1.5**2 / 1.5) * 2
    assert chi2_of_table(table) == pytest.approx(chi)
    h_c = -(0.4 * math.log2(0.4) + 2 * 0.3 * math.log2(0.3))
    h_row1 = -(0.8 * math.log2(0.8) + 0.2 * math.log2(0.2))
    h_row2 = -(0.4 * math.log2(0.4) + 0.6 * math.log2(0.6))
    assert information_gain_of_table(table) == pytest.approx(h_c - 0.5 * h_row1 - 0.5 * h_row2)


def test_mdl_cuts_a_clean_boundary_once():
    # 1..8 with classes 0,0,0,0,1,1,1,1: gain 1 bit > (log2 7 + log2 7 - 2) / 8 = 0.45, so one
    # cut at the midpoint 4.5; both halves are pure, so nothing more.
    x = np.arange(1.0, 9.0)
    y = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    codes, cuts = mdl_codes(x, y, 2)
    assert cuts.tolist() == [4.5]
    assert codes.tolist() == [0, 0, 0, 0, 1, 1, 1, 1]


def test_mdl_rejects_a_cut_too_small_to_pay_for_itself():
    # Four points 0,1,0,1: no split gains enough to beat the MDL cost; one bin.
    x = np.array([1.0, 2.0, 3.0, 4.0])
    y = np.array([0, 1, 0, 1])
    codes, cuts = mdl_codes(x, y, 2)
    assert cuts.size == 0 and set(codes.tolist()) == {0}


def test_mdl_three_intervals_and_candidate_limit():
    rng = np.random.default_rng(0)
    x = rng.random(3000)
    y = np.digitize(x, [0.3, 0.7])               # classes 0 | 1 | 2 by value
    exact = mdl_codes(x, y, 3, max_candidates=None)[1]
    assert len(exact) == 2 and np.allclose(exact, [0.3, 0.7], atol=1e-3)
    # With 64 quantile candidates a boundary falls inside a candidate bin, which MDL may then
    # isolate (a cut on each side): cuts stay within a bin width, IG almost unchanged.
    coarse = mdl_codes(x, y, 3, max_candidates=64)[1]
    assert all(min(abs(c - 0.3), abs(c - 0.7)) < 2 / 64 for c in coarse)
    ig_exact = info_gain({"x": x}, y, max_candidates=None).scores["x"]
    ig_coarse = info_gain({"x": x}, y, max_candidates=64).scores["x"]
    assert ig_coarse == pytest.approx(ig_exact, abs=0.02)


def test_equal_values_never_split():
    x = np.array([1.0] * 10 + [2.0] * 10)
    y = np.array([0] * 5 + [1] * 5 + [1] * 10)
    for method in ("mdl", "equal_frequency", "unique"):
        codes = discretise(x, y, 2, method, bins=4)
        assert len(set(codes[:10])) == 1 and len(set(codes[10:])) == 1


def test_equal_frequency_bins():
    x = np.arange(1.0, 11.0)
    codes = discretise(x, np.zeros(10, int), 1, "equal_frequency", bins=5)
    assert codes.tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4]


def brute_force_relieff(X, y, k):
    """Eq. 4.3 with every point as a target, written plainly: O(n²) distances."""
    span = np.where(np.ptp(X, axis=0) > 0, np.ptp(X, axis=0), 1.0)
    Z = (X - X.min(axis=0)) / span
    classes, counts = np.unique(y, return_counts=True)
    prior = dict(zip(classes, counts / len(y)))
    W = np.zeros(X.shape[1])
    for t in range(len(y)):
        dist = np.abs(Z - Z[t]).sum(axis=1)
        dist[t] = np.inf
        for c in classes:
            members = np.flatnonzero(y == c)
            members = members[members != t]
            nearest = members[np.argsort(dist[members], kind="stable")[:k]]
            mean_diff = np.abs(Z[nearest] - Z[t]).mean(axis=0)
            W += -mean_diff if c == y[t] else prior[c] / (1 - prior[y[t]]) * mean_diff
    return W / len(y)


def test_relieff_equals_brute_force(informative_table):
    table, y = informative_table(300, n_classes=3, seed=5)
    X = np.column_stack([table.column(c).to_numpy() for c in table.column_names]).astype(np.float64)
    ours = relieff(table, y, neighbours=10, samples=None).scores
    reference = brute_force_relieff(X, y, 10)
    assert np.allclose([ours[c] for c in table.column_names], reference, rtol=1e-9, atol=1e-12)


def test_relieff_agrees_with_skrebate(informative_table, column_names):
    skrebate = pytest.importorskip("skrebate", reason="skrebate is the test-only ReliefF reference")
    table, y = informative_table(400, n_classes=3, seed=7)
    X = np.column_stack([table.column(c).to_numpy() for c in table.column_names]).astype(np.float64)
    theirs = skrebate.ReliefF(n_neighbors=10, n_features_to_select=X.shape[1]).fit(X, y).feature_importances_
    ours = relieff(table, y, neighbours=10, samples=None).scores
    assert same_informative_ranking(ours, dict(zip(table.column_names, theirs)), column_names[0]), (ours, theirs)


def test_relieff_sampled_close_to_full(informative_table, column_names):
    table, y = informative_table(4000, n_classes=3, seed=2)
    full = relieff(table, y, samples=None).scores
    sampled = relieff(table, y, samples=800, seed=1).scores
    assert same_informative_ranking(full, sampled, column_names[0]), (full, sampled)


def same_informative_ranking(a: dict, b: dict, informative) -> bool:
    """Both rank the three informative features above the three noise features. Their order
    within each group is left out: two informative features score alike, and the noise features
    all about 0, so a Spearman rho over all six moved with the data and the sample
    (benchmarks/threshold_spread.py relieff_agreement, 4 seeds x 1 / 2 threads: rho sampled / full
    0.97 +- 0.05, down to 0.886; against skrebate 0.986 +- 0.027), while this property held for
    every seed and thread count. Rankings blind to the class get it 1 time in 20."""
    def top(scores):
        return set(sorted(scores, key=scores.get, reverse=True)[:3])
    return top(a) == top(b) == set(informative)
