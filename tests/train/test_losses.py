"""class_weights against hand-computed values; WeightedCrossEntropy against a direct computation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pcss.errors import ConfigError
from pcss.train import WeightedCrossEntropy, class_weights

# counts 10, 30, 0, 60 of 100: f = 0.1, 0.3, (absent), 0.6; the median over present classes is 0.3
COUNTS = np.array([10, 30, 0, 60])


@pytest.mark.parametrize("formula, expected", [
    ("median_frequency", [3.0, 1.0, 0.0, 0.5]),
    ("inverse_frequency", [1 / 0.101, 1 / 0.301, 0.0, 1 / 0.601]),
    ("inverse_log", [1 / math.log(1.12), 1 / math.log(1.32), 0.0, 1 / math.log(1.62)]),
    ("none", [1.0, 1.0, 0.0, 1.0]),
])
def test_class_weight_formulas(formula, expected):
    w = class_weights(COUNTS, formula)
    assert w.dtype == np.float32
    np.testing.assert_allclose(w, expected, rtol=1e-6)


def test_median_frequency_is_the_default_and_the_median_of_an_even_count_is_the_midpoint():
    np.testing.assert_allclose(class_weights(np.array([1, 3])), [2.0, 2 / 3], rtol=1e-6)
    np.testing.assert_array_equal(class_weights(COUNTS), class_weights(COUNTS, "median_frequency"))


def test_inverse_frequency_takes_eps():
    np.testing.assert_allclose(class_weights(np.array([1, 1]), "inverse_frequency", eps=0.5), [1.0, 1.0])


def test_class_weight_refusals():
    with pytest.raises(ConfigError, match="'median'"):
        class_weights(COUNTS, "median")
    with pytest.raises(ValueError, match=">= 0"):
        class_weights(np.array([1, -1]))
    with pytest.raises(ValueError, match="all 0"):
        class_weights(np.zeros(3))
    with pytest.raises(ValueError, match="1-d"):
        class_weights(np.ones((2, 2)))


def by_hand(logits, target, weights, ignore=-1, per="weights"):
    """-sum_n w_{t_n} log softmax(logits_n)[t_n] / (sum_n w_{t_n} or N), counted n only."""
    num = den = 0.0
    b, c, h, w = logits.shape
    for i in range(b):
        for y in range(h):
            for x in range(w):
                t = int(target[i, y, x])
                if t == ignore:
                    continue
                z = [float(logits[i, k, y, x]) for k in range(c)]
                log_p = z[t] - math.log(sum(math.exp(v) for v in z))
                num -= weights[t] * log_p
                den += weights[t] if per == "weights" else 1.0
    return num / den


def test_weighted_cross_entropy_equals_a_direct_computation_with_ignore():
    logits = torch.tensor([[[[2.0, -1.0], [0.5, 0.0]],
                            [[0.0, 1.5], [0.5, 3.0]],
                            [[-1.0, 0.0], [1.0, -2.0]]]])          # (1, 3, 2, 2)
    target = torch.tensor([[[0, 2], [-1, 1]]])
    weights = [0.5, 2.0, 4.0]

    loss = WeightedCrossEntropy(weights, ignore_index=-1)(logits, target)
    assert loss.item() == pytest.approx(by_hand(logits, target, weights), rel=1e-6)
    torch_mean = torch.nn.functional.cross_entropy(logits, target, weight=torch.tensor(weights), ignore_index=-1)
    assert loss.item() == pytest.approx(torch_mean.item(), rel=1e-6)

    count = WeightedCrossEntropy(weights, normalisation="count")(logits, target)
    assert count.item() == pytest.approx(by_hand(logits, target, weights, per="count"), rel=1e-6)


def test_weighted_cross_entropy_other_ignore_id_gradients_and_empty_batches():
    logits = torch.randn(2, 3, 4, 4, generator=torch.Generator().manual_seed(0), requires_grad=True)
    target = torch.randint(0, 3, (2, 4, 4), generator=torch.Generator().manual_seed(1))
    target[0, 0] = 255
    loss = WeightedCrossEntropy([1.0, 1.0, 3.0], ignore_index=255)(logits, target)
    assert loss.item() == pytest.approx(by_hand(logits.detach(), target, [1.0, 1.0, 3.0], ignore=255), rel=1e-5)
    loss.backward()
    assert torch.isfinite(logits.grad).all() and logits.grad[0, :, 0].abs().sum() == 0

    nothing = torch.full((2, 4, 4), -1)
    empty = WeightedCrossEntropy([1.0, 1.0, 1.0])(logits, nothing)
    assert empty.item() == 0.0
    only_weightless = WeightedCrossEntropy([0.0, 1.0, 1.0])(logits, torch.zeros(2, 4, 4, dtype=torch.long))
    assert only_weightless.item() == 0.0
    unweighted = WeightedCrossEntropy(None)(logits, target.clamp(max=2))
    assert unweighted.item() == pytest.approx(
        torch.nn.functional.cross_entropy(logits, target.clamp(max=2)).item(), rel=1e-6)


def test_weighted_cross_entropy_refusals():
    with pytest.raises(ValueError, match="2 class weights for logits of 3 classes"):
        WeightedCrossEntropy([1.0, 1.0])(torch.zeros(1, 3, 2), torch.zeros(1, 2, dtype=torch.long))
    with pytest.raises(ValueError, match=">= 0"):
        WeightedCrossEntropy([1.0, -1.0])
    with pytest.raises(ConfigError, match="normalisation"):
        WeightedCrossEntropy([1.0], normalisation="mean")
