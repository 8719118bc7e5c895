"""Every scorer ranks informative features above pure noise, deterministically, and counts
the points it leaves out."""

from __future__ import annotations

import numpy as np
import pytest

from pcss.errors import CloudFormatError
from pcss.selection import SCORERS, chi_squared, info_gain, relieff, rf_importance, score

SETTINGS = {"ig": {}, "chi2": {}, "relieff": {"samples": 1000, "seed": 3},
            "rf": {"trees": 30, "sample": 4000, "seed": 3}}


@pytest.mark.parametrize("method", list(SCORERS))
def test_informative_above_noise(method, informative_table, column_names):
    table, y = informative_table(6000)
    informative, noise = column_names
    scores = score(table, y, [method], SETTINGS)[method].scores
    # benchmarks/threshold_spread.py selection_separation (4 data / sample seeds x 1 / 2 threads):
    # the gap lowest informative - highest noise, IG 0.798 +- 0.005, Chi2 5586 +- 48, ReliefF
    # 0.118 +- 0.003, RF 0.247 +- 0.015 (17-155 sd above 0); a class-blind scorer: about 0
    assert min(scores[f] for f in informative) > max(scores[f] for f in noise), scores


@pytest.mark.parametrize("method", ["ig", "chi2"])
def test_noise_scores_about_zero_under_mdl(method, informative_table, column_names):
    # MDL finds no cut worth its description length in pure noise, so IG and Chi² are 0.
    table, y = informative_table(6000)
    scores = score(table, y, [method])[method].scores
    assert all(scores[f] == 0.0 for f in column_names[1]), scores


@pytest.mark.parametrize("method", list(SCORERS))
def test_seeded_and_deterministic(method, informative_table):
    table, y = informative_table(3000)
    first = score(table, y, [method], SETTINGS)[method].scores
    again = score(table, y, [method], SETTINGS)[method].scores
    assert first == again


def test_other_seed_other_sample(informative_table):
    table, y = informative_table(3000)
    a = relieff(table, y, samples=200, seed=1).scores
    b = relieff(table, y, samples=200, seed=2).scores
    assert a != b


def test_undefined_and_ignored_points_are_excluded_and_counted(informative_table):
    table, y = informative_table(2000)
    arr = table.column("planarity_k100").to_numpy().copy()
    arr[:50] = np.nan
    arr[50:53] = np.inf
    table = table.set_column(0, "planarity_k100", [arr])
    y = y.copy()
    y[100:130] = -1
    y[0:10] = -1          # ignored and undefined: counted once, as ignored
    for scorer in (info_gain, chi_squared, relieff, rf_importance):
        result = scorer(table, y, ignore_class=-1)
        assert (result.points, result.undefined, result.ignored) == (2000 - 43 - 40, 43, 40)
        assert all(np.isfinite(v) for v in result.scores.values())


def test_only_named_columns_are_scored(informative_table):
    table, y = informative_table(500)
    result = info_gain(table, y, columns=["planarity_k100", "linearity_k100"])
    assert list(result.scores) == ["planarity_k100", "linearity_k100"]


def test_one_class_is_an_error(informative_table):
    table, _ = informative_table(100)
    with pytest.raises(CloudFormatError, match="at least two classes"):
        info_gain(table, np.zeros(100, int))


def test_length_mismatch_names_the_source(informative_table):
    table, y = informative_table(100)
    with pytest.raises(CloudFormatError, match="tile.parquet.*99"):
        chi_squared(table, y[:99], source="tile.parquet")


def test_rf_importances_sum_to_one(informative_table):
    table, y = informative_table(2000)
    scores = rf_importance(table, y, trees=10, sample=None, seed=0).scores
    assert sum(scores.values()) == pytest.approx(1.0)
