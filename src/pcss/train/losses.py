"""Class weights from training frequencies, and the weighted cross-entropy of thesis eq. 3.14."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from pcss.errors import ConfigError

FORMULAS = ("median_frequency", "inverse_frequency", "inverse_log", "none")


def class_weights(counts: np.ndarray, formula: str = "median_frequency", *, eps: float = 0.001) -> np.ndarray:
    """float32 weight per class from its training count (elements of that class, ignored ones excluded).

    With f_c = count_c / sum(counts):

    ``"median_frequency"`` (the default)
        w_c = median(f over the classes present) / f_c: median frequency balancing of Eigen &
        Fergus (2015, "Predicting depth, surface normals and semantic labels with a common
        multi-scale convolutional architecture"), the class weighting of MATLAB's
        semantic-segmentation examples (the thesis ran MATLAB). Eigen & Fergus (and MATLAB's
        example, ``PixelCount ./ ImagePixelCount``) take f_c over the images where c is present;
        from class totals alone f_c is over all elements, so the weights differ from theirs by
        each class's share of images it occurs in. The median class gets 1, rarer ones more.
    ``"inverse_frequency"``
        w_c = 1 / (f_c + eps), eps = 0.001: RangeNet++ (Milioto et al. 2019) and SalsaNext
        (Cortinhal et al. 2020), whose training code uses exactly this with eps 0.001.
    ``"inverse_log"``
        w_c = 1 / ln(1.02 + f_c): ENet (Paszke et al. 2016); bounded by 1 / ln 1.02 ~ 50.5.
    ``"none"``
        w_c = 1: plain cross-entropy.

    A class absent from the training data (count 0) gets weight 0 under every formula; its
    weight never enters the loss (no target is of that class), and 0 keeps it out of the median.
    """
    counts = np.asarray(counts)
    if counts.ndim != 1 or counts.size == 0:
        raise ValueError(f"class counts must be a non-empty 1-d array, got shape {counts.shape}")
    counts = counts.astype(np.float64)
    if not np.all(np.isfinite(counts)) or np.any(counts < 0):
        raise ValueError(f"class counts must be finite and >= 0, got {counts.tolist()}")
    if formula not in FORMULAS:
        raise ConfigError(f"class weight formula {formula!r} is not one of {', '.join(FORMULAS)}")
    if not eps > 0:
        raise ConfigError(f"class weight eps must be > 0, got {eps!r}")
    total = counts.sum()
    if total <= 0:
        raise ValueError("class counts are all 0: no labelled training element to weight classes by")
    present = counts > 0
    freq = counts / total
    weights = np.zeros_like(freq)
    f = freq[present]
    if formula == "median_frequency":
        weights[present] = np.median(f) / f
    elif formula == "inverse_frequency":
        weights[present] = 1.0 / (f + eps)
    elif formula == "inverse_log":
        weights[present] = 1.0 / np.log(1.02 + f)
    else:
        weights[present] = 1.0
    return weights.astype(np.float32)


class WeightedCrossEntropy(torch.nn.Module):
    """Cross-entropy with a weight per class, elements whose target is ``ignore_index`` left out.

    Thesis eq. 3.14: Loss = -1/N sum_n sum_i w_i p_i^n log(p^_i^n), p^ the softmax of the logits.
    The normalisation (``normalisation``):

    ``"weights"`` (the default)
        divide by the sum of the weights of the counted elements, sum_n w_{t_n}: what torch's
        ``cross_entropy(weight=..., reduction="mean")`` does (and RangeNet++ / SalsaNext train
        with). The loss's scale then does not depend on the batch's mix of classes.
    ``"count"``
        divide by N, the number of counted elements: eq. 3.14 as printed (MATLAB's
        ``crossentropy`` with class weights). Differs from "weights" by the batch's mean weight.

    Logits (B, C, ...) against targets (B, ...). A batch with no counted element (all ignored,
    or only zero-weight classes) has loss 0, not 0/0 = NaN. The per-element terms are torch's
    ``cross_entropy`` (log-softmax and all), computed in float32.
    """

    def __init__(self, weights=None, ignore_index: int = -1, normalisation: str = "weights"):
        super().__init__()
        if normalisation not in ("weights", "count"):
            raise ConfigError(f"cross-entropy normalisation {normalisation!r} is not 'weights' or 'count'")
        if weights is not None:
            weights = torch.as_tensor(np.asarray(weights, dtype=np.float32))
            if weights.dim() != 1 or not torch.all(torch.isfinite(weights)) or torch.any(weights < 0):
                raise ValueError("class weights must be a 1-d array of finite values >= 0")
        self.register_buffer("weight", weights)
        self.ignore_index = int(ignore_index)
        self.normalisation = normalisation

    def forward(self, logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        logits = logits.float()
        weight = None if self.weight is None else self.weight.to(logits.device)
        if weight is not None and weight.numel() != logits.shape[1]:
            raise ValueError(f"{weight.numel()} class weights for logits of {logits.shape[1]} classes")
        total = F.cross_entropy(logits, target, weight=weight, ignore_index=self.ignore_index,
                                reduction="sum")
        counted = target != self.ignore_index
        if weight is None or self.normalisation == "count":
            denominator = counted.sum().to(total.dtype)
        else:
            denominator = (weight[torch.where(counted, target, 0)] * counted).sum()
        return total / torch.where(denominator > 0, denominator, torch.ones_like(denominator))

    def extra_repr(self) -> str:
        classes = "unweighted" if self.weight is None else f"{self.weight.numel()} classes"
        return f"{classes}, ignore_index={self.ignore_index}, normalisation={self.normalisation!r}"
