"""U-Net (Ronneberger et al. 2015) in the layout of milesial/Pytorch-UNet, for range images.

Encoder: a double convolution (3×3 conv, BN, ReLU, twice) at widths base·(1, 2, 4, 8, 16) with a 2×2
max pooling before each of the four deeper levels. Decoder: 2×2 transposed convolutions up-sample,
the encoder's feature map of the same size is concatenated (skip first, then the up-sampled map) and a
double convolution halves the width; a 1×1 convolution gives the class logits. Total stride 16.
With ``base_channels`` 64, 5 input bands and 20 classes it has 31,040,020 parameters (the reference
implementation's ≈ 31.0 M).
"""

from __future__ import annotations

import torch
from torch import nn

from .blocks import RangeNetwork, conv_bn_relu, widths


def double_conv(in_channels: int, out_channels: int) -> nn.Sequential:
    return nn.Sequential(conv_bn_relu(in_channels, out_channels), conv_bn_relu(out_channels, out_channels))


class UpStep(nn.Module):
    """2×2 transposed-conv up-sampling to half the width, concatenation with the skip, double conv."""

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        self.up = nn.ConvTranspose2d(in_channels, in_channels // 2, kernel_size=2, stride=2)
        self.conv = double_conv(in_channels // 2 + out_channels, out_channels)

    def forward(self, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        return self.conv(torch.cat([skip, self.up(x)], dim=1))


class UNet(RangeNetwork):
    stride = 16

    def __init__(self, in_channels: int, n_classes: int, base_channels: int = 64, pad_mode: str = "zeros"):
        super().__init__(in_channels, n_classes, pad_mode)
        w = widths(base_channels, (1, 2, 4, 8, 16))
        self.inc = double_conv(in_channels, w[0])
        self.downs = nn.ModuleList(
            nn.Sequential(nn.MaxPool2d(2), double_conv(w[i], w[i + 1])) for i in range(4))
        self.ups = nn.ModuleList(UpStep(w[i + 1], w[i]) for i in reversed(range(4)))
        self.outc = nn.Conv2d(w[0], n_classes, kernel_size=1)

    def body(self, x: torch.Tensor) -> torch.Tensor:
        skips = [self.inc(x)]
        for down in self.downs:
            skips.append(down(skips[-1]))
        x = skips.pop()
        for up in self.ups:
            x = up(x, skips.pop())
        return self.outc(x)
