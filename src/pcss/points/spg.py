"""Superpoint Graph's network in pure torch: a PointNet embeds each superpoint, gated recurrent
edge-conditioned convolutions (ECC + GRU) pass messages along the superedges, and a linear
classifier labels each superpoint from all its states (Landrieu and Simonovsky, CVPR 2018;
the layer widths and defaults of the reference's ``learning/main.py``, Semantic3D's
``gru_10,f_8``).

- **PointNet** (per superpoint, ``points`` sampled points x ``in_features`` channels, the first
  three x, y, z centred and scaled by the superpoint's diameter): a spatial transformer on the
  first ``stn_features`` channels ([64, 64, 128] then [128, 64], a 2 x 2 transform of x, y, at
  identity when initialised), shared point layers [64, 64, 128, 128, 256] with batch norm, a
  max-pool, the diameter appended, then [256, 64, 32] (no norm after the last). A superpoint of
  fewer than ``min_points`` points gets a zero embedding, as in the reference.
- **ECC-GRU**: a filter network on the 13 edge features ([32, 128, 64], batch norm after the
  third layer, no bias in the last, orthogonal initialisation) gives each superedge one weight
  per channel (element-wise filters); each of ``iterations`` steps averages the weighted states
  of a superpoint's neighbours (``index_select`` / ``index_add_``, no compiled kernels) and
  feeds them to one GRU cell shared by all steps, with an input gate σ(W h) ⊙ x and instance
  normalisation of its two pre-activations.
- **Classifier**: the initial state and the ``iterations`` states concatenated (11 x 32 = 352)
  -> Linear(352, classes).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional as F


EVAL_CHUNK = 4096     # superpoints per embedding call in eval (about 0.5 GB of activations)


@dataclass(frozen=True)
class SpgConfig:
    """The reference's defaults (Semantic3D): 11 point channels, 13 edge features, 8 classes."""
    classes: int = 8
    in_features: int = 11
    stn_features: int = 11
    edge_features: int = 13
    points: int = 128
    min_points: int = 40
    point_widths: tuple[int, ...] = (64, 64, 128, 128, 256)
    head_widths: tuple[int, ...] = (256, 64, 32)
    stn_widths: tuple[int, ...] = (64, 64, 128)
    stn_head_widths: tuple[int, ...] = (128, 64)
    filter_widths: tuple[int, ...] = (32, 128, 64)
    filter_norm_at: int = 2
    iterations: int = 10

    @property
    def state(self) -> int:
        return self.head_widths[-1]


def _shared(widths, first):
    """Point-wise layers (1x1 convolutions) with batch norm and ReLU."""
    layers, width = [], first
    for w in widths:
        layers += [nn.Conv1d(width, w, 1), nn.BatchNorm1d(w), nn.ReLU(inplace=True)]
        width = w
    return nn.Sequential(*layers)


def _dense(widths, first, norm_last=True):
    layers, width = [], first
    for i, w in enumerate(widths):
        layers.append(nn.Linear(width, w))
        if norm_last or i < len(widths) - 1:
            layers += [nn.BatchNorm1d(w), nn.ReLU(inplace=True)]
        width = w
    return nn.Sequential(*layers)


class SpatialTransformer(nn.Module):
    """A 2 x 2 transform of x, y from the first channels of a superpoint's points."""

    def __init__(self, features: int, widths, head_widths):
        super().__init__()
        self.points = _shared(widths, features)
        self.head = _dense(head_widths, widths[-1])
        self.project = nn.Linear(head_widths[-1], 4)
        nn.init.zeros_(self.project.weight)
        nn.init.zeros_(self.project.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        pooled = self.points(x).amax(dim=2)
        return self.project(self.head(pooled)).view(-1, 2, 2) + torch.eye(2, device=x.device, dtype=x.dtype)


class PointNetEmbedding(nn.Module):
    def __init__(self, config: SpgConfig):
        super().__init__()
        self.stn_features = config.stn_features
        self.stn = SpatialTransformer(config.stn_features, config.stn_widths, config.stn_head_widths)
        self.points = _shared(config.point_widths, config.in_features)
        self.head = _dense(config.head_widths, config.point_widths[-1] + 1, norm_last=False)

    def forward(self, points: torch.Tensor, diameter: torch.Tensor) -> torch.Tensor:
        """``points``: (S, in_features, P); ``diameter``: (S,). Returns (S, state)."""
        transform = self.stn(points[:, :self.stn_features])
        xy = torch.bmm(points[:, :2].transpose(1, 2), transform).transpose(1, 2)
        x = torch.cat([xy, points[:, 2:]], dim=1)
        pooled = self.points(x).amax(dim=2)
        return self.head(torch.cat([pooled, diameter.view(-1, 1).to(pooled.dtype)], dim=1))


def filter_network(config: SpgConfig) -> nn.Sequential:
    """Edge features -> one weight per state channel."""
    layers, width = [], config.edge_features
    for i, w in enumerate(config.filter_widths):
        linear = nn.Linear(width, w)
        nn.init.orthogonal_(linear.weight, gain=nn.init.calculate_gain("relu"))
        layers.append(linear)
        if i == config.filter_norm_at:
            layers.append(nn.BatchNorm1d(w))
        layers.append(nn.ReLU(inplace=True))
        width = w
    last = nn.Linear(width, config.state, bias=False)
    nn.init.orthogonal_(last.weight)
    layers.append(last)
    return nn.Sequential(*layers)


class GatedGRUCell(nn.GRUCell):
    """A GRU cell with an input gate σ(W h) ⊙ x and instance normalisation of its input and
    hidden pre-activations (each row normalised over its 3 x hidden values, no parameters)."""

    def __init__(self, size: int):
        super().__init__(size, size, bias=True)
        self.gate = nn.Linear(size, size)

    def forward(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:  # type: ignore[override]
        x = torch.sigmoid(self.gate(h)) * x
        gi = _row_norm(F.linear(x, self.weight_ih)) + self.bias_ih
        gh = _row_norm(F.linear(h, self.weight_hh)) + self.bias_hh
        i_r, i_z, i_n = gi.chunk(3, dim=1)
        h_r, h_z, h_n = gh.chunk(3, dim=1)
        reset = torch.sigmoid(i_r + h_r)
        update = torch.sigmoid(i_z + h_z)
        new = torch.tanh(i_n + reset * h_n)
        return new + update * (h - new)


def _row_norm(x: torch.Tensor, eps: float = 1e-5) -> torch.Tensor:
    mean = x.mean(dim=1, keepdim=True)
    var = x.var(dim=1, unbiased=False, keepdim=True)
    return (x - mean) / torch.sqrt(var + eps)


def mean_messages(h: torch.Tensor, source: torch.Tensor, target: torch.Tensor,
                  weight: torch.Tensor) -> torch.Tensor:
    """Per superpoint, the mean over its superedges (``source`` = it) of the neighbour's state
    weighted channel by channel; 0 for a superpoint without superedges."""
    messages = h.index_select(0, target) * weight
    out = torch.zeros_like(h).index_add_(0, source, messages)
    degree = torch.zeros(h.shape[0], device=h.device, dtype=h.dtype).index_add_(
        0, source, torch.ones_like(source, dtype=h.dtype))
    return out / degree.clamp(min=1).unsqueeze(1)


class SuperpointGraphNet(nn.Module):
    def __init__(self, config: SpgConfig = SpgConfig()):
        super().__init__()
        self.config = config
        self.embed = PointNetEmbedding(config)
        self.filters = filter_network(config)
        self.cell = GatedGRUCell(config.state)
        self.classify = nn.Linear(config.state * (config.iterations + 1), config.classes)

    def forward(self, points: torch.Tensor, diameter: torch.Tensor, counts: torch.Tensor,
                source: torch.Tensor, target: torch.Tensor, edge_features: torch.Tensor,
                expand: torch.Tensor | None = None) -> torch.Tensor:
        """Logits (S, classes) of S superpoints: ``points`` (S, in_features, P) sampled from
        each, ``diameter`` (S,), ``counts`` (S,) their point counts (below ``min_points``: zero
        embedding), superedges ``source[e] -> target[e]`` with ``edge_features`` (E, 13).
        With ``expand`` (a superpoint per point), the logits of those points instead."""
        valid = torch.nonzero(counts >= self.config.min_points).flatten()
        h = torch.zeros(points.shape[0], self.config.state, device=points.device, dtype=points.dtype)
        # eval: the embedding in chunks of superpoints (independent in eval), to bound the memory
        # of a whole graph's pass; training batches are bounded by the graph sampling
        step = len(valid) if self.training or len(valid) == 0 else EVAL_CHUNK
        for start in range(0, len(valid), max(step, 1)):
            chunk = valid[start:start + step]
            h[chunk] = self.embed(points[chunk], diameter[chunk]).to(h.dtype)
        weight = self.filters(edge_features) if edge_features.shape[0] else edge_features.new_zeros(0, self.config.state)
        states = [h]
        for _ in range(self.config.iterations):
            h = self.cell(mean_messages(h, source, target, weight), h)
            states.append(h)
        logits = self.classify(torch.cat(states, dim=1))
        return logits if expand is None else logits.index_select(0, expand)

