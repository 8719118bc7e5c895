"""RandLA-Net (Hu et al. 2020) in pure torch, the architecture of Open3D-ML's ``RandLANet``.

The network is plain tensor code: every neighbour, sub-sampling and up-sampling index comes
prepared with the batch (``pcss.points.sampling.layer_indices``, in the data loader). Inputs,
for a batch of B samples of N points and L layers (N_0 = N, N_{l+1} = N_l // ratio_l):

- ``features`` (B, N, in_channels): xyz (relative to the tile offset) first, then RGB and the
  subset's geometric features;
- ``coords[l]`` (B, N_l, 3), ``neighbours[l]`` (B, N_l, k), ``pool[l]`` (B, N_{l+1}, k),
  ``upsample[l]`` (B, N_l, 1), one of each per layer.

Output: class logits (B, n_classes, N) (the class dimension second, as the training loop and
torch's cross-entropy take them).

Layout: Open3D-ML keeps (B, C, N, K) tensors for 1 × 1 convolutions and permutes for every
gather and every attention; here every tensor is channel-last, (B, N, K, C), so the shared MLPs
are ``nn.Linear`` matmuls, a gather is one ``index_select`` over the flattened batch and nothing
is permuted. The parameters are the same, one for one (a 1 × 1 convolution's weight is a
linear layer's, transposed for Open3D-ML's decoder's transposed convolutions), so the count
(4,994,928 for in_channels 6, 8 classes and the Toronto-3D configuration) and the function are
those of the reference; ``benchmarks/randlanet_parity.py`` loads Open3D-ML's weights into this
network and compares outputs and speed. Kept as the reference has them: a bias on every linear
layer (also before batch norm), batch norm with eps 1e-6 and momentum 0.01, LeakyReLU slopes 0.2
everywhere but 0.01 after each residual sum, and the second attentive pooling's position
encoding computed from the first's encoded relative positions.

CPU inference (no autograd) runs each local feature aggregation over blocks of points
(``point_blocks``), so that its (rows, K, C) intermediates stay in cache: the same result, about
half the time of one 65,536-point block.

Only torch and the standard library are imported here.
"""

from __future__ import annotations

from typing import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from pcss.train.publish import count_parameters  # noqa: F401  (re-exported: the network's size)

TORONTO3D_DIMS = (16, 64, 128, 256, 512)


def gather(features: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """features (B, N, C) at index (B, M, K) -> (B, M, K, C): one index_select over the batch."""
    b, n, c = features.shape
    offset = (torch.arange(b, device=index.device) * n).view(b, *([1] * (index.dim() - 1)))
    flat = torch.index_select(features.reshape(b * n, c), 0, (index + offset).reshape(-1))
    return flat.view(*index.shape, c)


class Unit(nn.Module):
    """Linear (with bias), batch norm over every element, LeakyReLU: Open3D-ML's SharedMLP."""

    def __init__(self, in_features: int, out_features: int, *, bn: bool = True, slope: float | None = 0.2):
        super().__init__()
        self.linear = nn.Linear(in_features, out_features)
        self.bn = nn.BatchNorm1d(out_features, eps=1e-6, momentum=0.01) if bn else None
        self.slope = slope

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.linear(x)
        if self.bn is not None:
            y = self.bn(y.reshape(-1, y.shape[-1])).view(y.shape)
        return y if self.slope is None else F.leaky_relu(y, self.slope)


def relative_position(coords: torch.Tensor, neighbours: torch.Tensor, rows: slice = slice(None)) -> torch.Tensor:
    """The 10-d local spatial encoding input of every (point, neighbour) pair, (B, M, K, 10):
    [|p_i - p_k|, p_i - p_k, p_i, p_k] (the paper's eq. 1, in the reference's order), for the
    points ``rows`` of ``coords`` whose neighbours (B, M, K) are given (all of them by default)."""
    neighbour_xyz = gather(coords, neighbours)
    centre = coords[:, rows].unsqueeze(2).expand_as(neighbour_xyz)
    offset = centre - neighbour_xyz
    distance = torch.sqrt(torch.sum(offset * offset, dim=-1, keepdim=True))
    return torch.cat([distance, offset, centre, neighbour_xyz], dim=-1)


# Elements of one (B, rows, K, width) intermediate of a CPU inference block: 4 MB in float32, in
# cache and under glibc's 32 MB mmap threshold (larger tensors are mapped and faulted in afresh at
# each allocation: the likely reasons). Measured on a 65,536-point Toronto-3D forward, one thread:
# CPU time 2.5 s in one block, 1.15 s with 2**20 or 2**21, 1.5 s with 2**22, 1.3 s with 2**19.
BLOCK_ELEMENTS = 2 ** 20
# Blocks of a row or two take other BLAS kernels, which can round an ulp differently.
MIN_BLOCK_ROWS = 32


def point_blocks(neighbours: torch.Tensor, width: int) -> list[slice]:
    """The rows of points a local feature aggregation takes at once: all of them while autograd
    records or off the CPU (a GPU wants large kernels); in CPU inference, blocks of about
    ``BLOCK_ELEMENTS``. Every operation is per point, so the result does not depend on the blocks
    (bit-identical: tests/points/test_randlanet.py)."""
    b, n, k = neighbours.shape
    if torch.is_grad_enabled() or neighbours.device.type != "cpu":
        return [slice(0, n)]
    rows = max(MIN_BLOCK_ROWS, BLOCK_ELEMENTS // (b * k * width))
    return [slice(start, min(n, start + rows)) for start in range(0, n, rows)]


def _join(parts: list[torch.Tensor]) -> torch.Tensor:
    return parts[0] if len(parts) == 1 else torch.cat(parts, dim=1)


class AttentivePooling(nn.Module):
    """Scores per feature and neighbour (a linear layer, softmax over the k neighbours), the
    score-weighted sum over the neighbours, then a shared MLP: (B, N, K, C) -> (B, N, out)."""

    def __init__(self, in_features: int, out_features: int):
        super().__init__()
        self.score = nn.Linear(in_features, in_features)
        self.mlp = Unit(in_features, out_features)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        weights = torch.softmax(self.score(x), dim=2)
        return self.mlp(torch.sum(weights * x, dim=2))


class DilatedResidualBlock(nn.Module):
    """Local feature aggregation twice (position encoding + attentive pooling), a residual
    shortcut: (B, N, d_in) -> (B, N, 2 d_out)."""

    def __init__(self, d_in: int, d_out: int):
        super().__init__()
        half = d_out // 2
        self.mlp1 = Unit(d_in, half)
        self.encode1 = Unit(10, half)
        self.pool1 = AttentivePooling(d_out, half)
        self.encode2 = Unit(half, half)
        self.pool2 = AttentivePooling(d_out, d_out)
        self.mlp2 = Unit(d_out, 2 * d_out, slope=None)
        self.shortcut = Unit(d_in, 2 * d_out, slope=None)

    def forward(self, coords: torch.Tensor, features: torch.Tensor, neighbours: torch.Tensor) -> torch.Tensor:
        x = self.mlp1(features)
        blocks = point_blocks(neighbours, self.mlp2.linear.in_features)
        pooled, positions = [], []
        for rows in blocks:
            position = self.encode1(relative_position(coords, neighbours[:, rows], rows))
            pooled.append(self.pool1(torch.cat([gather(x, neighbours[:, rows]), position], dim=-1)))
            positions.append(self.encode2(position))
        x = _join(pooled)       # the second aggregation gathers the first's output at any point
        x = _join([self.pool2(torch.cat([gather(x, neighbours[:, rows]), position], dim=-1))
                   for rows, position in zip(blocks, positions)])
        return F.leaky_relu(self.mlp2(x) + self.shortcut(features), 0.01)


class RandLANet(nn.Module):
    """``bn_momentum``: the running statistics' update weight (torch's convention). The reference's
    0.01 (TensorFlow's 0.99) needs thousands of steps before eval-mode statistics are the data's:
    a short training (the demo's, the tests') wants 0.1."""

    def __init__(self, in_channels: int, n_classes: int, dims: Sequence[int] = TORONTO3D_DIMS,
                 feature_dim: int = 8, dropout: float = 0.5, bn_momentum: float = 0.01):
        super().__init__()
        if in_channels < 3 or n_classes < 1:
            raise ValueError(f"RandLA-Net needs in_channels >= 3 (xyz first) and n_classes >= 1, "
                             f"got {in_channels}, {n_classes}")
        if not dims or any(d < 2 or d % 2 for d in dims):
            raise ValueError(f"RandLA-Net's layer widths must be even numbers >= 2, got {list(dims)}")
        if not 0 < bn_momentum <= 1:
            raise ValueError(f"bn_momentum must be in (0, 1], got {bn_momentum}")
        self.in_channels, self.n_classes, self.dims = in_channels, n_classes, tuple(dims)
        self.fc0 = Unit(in_channels, feature_dim)
        self.encoders = nn.ModuleList()
        skip_dims, width = [], feature_dim
        for i, d in enumerate(dims):
            self.encoders.append(DilatedResidualBlock(width, d))
            width = 2 * d
            skip_dims += [width, width] if i == 0 else [width]
        self.mlp = Unit(width, width)
        self.decoders = nn.ModuleList()
        for i in range(len(dims)):
            skip = skip_dims[-i - 2]
            self.decoders.append(Unit(skip + width, skip))
            width = skip
        self.head = nn.Sequential(Unit(width, 64), Unit(64, 32), nn.Dropout(dropout),
                                  Unit(32, n_classes, bn=False, slope=None))
        for m in self.modules():
            if isinstance(m, nn.BatchNorm1d):
                m.momentum = bn_momentum

    @property
    def num_layers(self) -> int:
        return len(self.dims)

    def forward(self, features: torch.Tensor, coords: Sequence[torch.Tensor], neighbours: Sequence[torch.Tensor],
                pool: Sequence[torch.Tensor], upsample: Sequence[torch.Tensor]) -> torch.Tensor:
        if features.dim() != 3 or features.shape[-1] != self.in_channels:
            raise ValueError(f"RandLANet expects features (B, N, {self.in_channels}), got {tuple(features.shape)}")
        if not (len(coords) == len(neighbours) == len(pool) == len(upsample) == self.num_layers):
            raise ValueError(f"RandLANet has {self.num_layers} layers: it needs that many coords, neighbours, "
                             f"pool and upsample tensors, got {len(coords)}, {len(neighbours)}, {len(pool)}, "
                             f"{len(upsample)}")
        x = self.fc0(features)
        skips = []
        for i, encoder in enumerate(self.encoders):
            encoded = encoder(coords[i], x, neighbours[i])
            x = gather(encoded, pool[i]).amax(dim=2)          # random sampling: max over the k neighbours
            skips += [encoded, x] if i == 0 else [x]
        x = self.mlp(x)
        for i, decoder in enumerate(self.decoders):
            up = gather(x, upsample[-i - 1]).squeeze(2)       # nearest up-sampling
            x = decoder(torch.cat([skips[-i - 2], up], dim=-1))
        return self.head(x).transpose(1, 2)


def from_open3d_ml(state: dict[str, torch.Tensor], model: RandLANet) -> dict[str, torch.Tensor]:
    """Open3D-ML's RandLANet state dict as this network's (for a model trained there, and for the
    parity check). The two register their parameters and buffers in the same order, one for one;
    1 × 1 convolution weights (out, in, 1, 1) become linear weights (out, in), the decoder's
    transposed convolutions' (in, out, 1, 1) transposed. A mismatch is a ValueError naming both keys."""
    ours = model.state_dict()
    if len(state) != len(ours):
        raise ValueError(f"Open3D-ML state dict has {len(state)} entries, this RandLANet {len(ours)}: "
                         "not the same configuration (layers, widths)")
    out = {}
    for (their_key, value), (key, mine) in zip(state.items(), ours.items()):
        if value.dim() == 4:
            if tuple(value.shape[2:]) != (1, 1):
                raise ValueError(f"Open3D-ML's {their_key} {tuple(value.shape)} is not a 1 x 1 convolution's")
            value = value[:, :, 0, 0]
            if their_key.startswith("decoder."):
                value = value.T
        if value.shape != mine.shape:
            raise ValueError(f"Open3D-ML's {their_key} {tuple(value.shape)} does not fit {key} {tuple(mine.shape)}")
        out[key] = value.contiguous()
    return out
