"""SegNet (Badrinarayanan et al. 2017), as in alexgkendall/SegNet-Tutorial, for range images.

Encoder: VGG-16's 13 convolutions (3×3 conv, BN, ReLU) in blocks of 2, 2, 3, 3, 3 at widths
base·(1, 2, 4, 8, 8), each block followed by a 2×2 max pooling that keeps its argmax indices (five
pools: 64 rows come down to 2; total stride 32). Decoder: the mirror image; each block up-samples with
``MaxUnpool2d`` at the indices of the matching encoder pooling (a sparse map: the values go back to the
positions the maxima came from, zeros elsewhere), then its convolutions mirror the encoder block's, the
last of them narrowing to the next block's width; the final one is the classifier, a 3×3 convolution
to the class logits (no BN, no ReLU). With ``base_channels`` 64, 5 input bands and 20 classes it has
29,447,764 parameters (the reference's ≈ 29.5 M; the Caffe model's convolutions also carry biases).
"""

from __future__ import annotations

import torch
from torch import nn

from .blocks import RangeNetwork, conv_bn_relu, widths

BLOCK_DEPTHS = (2, 2, 3, 3, 3)


class SegNet(RangeNetwork):
    stride = 32

    def __init__(self, in_channels: int, n_classes: int, base_channels: int = 64, pad_mode: str = "zeros"):
        super().__init__(in_channels, n_classes, pad_mode)
        w = widths(base_channels, (1, 2, 4, 8, 8))
        self.encoders = nn.ModuleList()
        previous = in_channels
        for depth, width in zip(BLOCK_DEPTHS, w):
            self.encoders.append(nn.Sequential(*(conv_bn_relu(previous if i == 0 else width, width)
                                                 for i in range(depth))))
            previous = width
        self.pools = nn.ModuleList(nn.MaxPool2d(2, stride=2, return_indices=True) for _ in BLOCK_DEPTHS)
        self.unpools = nn.ModuleList(nn.MaxUnpool2d(2, stride=2) for _ in BLOCK_DEPTHS)
        # decoders[k] mirrors encoders[k]; the decoders run from k = 4 down to 0.
        self.decoders = nn.ModuleList()
        for k, (depth, width) in enumerate(zip(BLOCK_DEPTHS, w)):
            out = w[k - 1] if k > 0 else width
            layers = [conv_bn_relu(width, width) for _ in range(depth - 1)]
            layers.append(conv_bn_relu(width, out) if k > 0 else nn.Conv2d(width, n_classes, 3, padding=1))
            self.decoders.append(nn.Sequential(*layers))

    def body(self, x: torch.Tensor) -> torch.Tensor:
        indices = []
        for encoder, pool in zip(self.encoders, self.pools):
            x, idx = pool(encoder(x))
            indices.append(idx)
        for k in reversed(range(len(BLOCK_DEPTHS))):
            x = self.decoders[k](self.unpools[k](x, indices[k]))
        return x
