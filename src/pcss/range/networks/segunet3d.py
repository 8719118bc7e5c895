"""SegUNet3D (thesis section 3.4.2.5): a U-Net stream and a SegNet stream over the same range image.

Each stream ends in its own class logits (B, C, H, W); the two are summed ("two vectors of 64 × M × P
from the last convolutions in decoder of U-Net and SegNet are summed, then the weights are normalized
in the softmax layer"). ``forward`` returns the summed logits; the softmax belongs to the loss and the
prediction. Its parameters are the two streams' together. Each stream pads the input to its own stride,
so ``SegUNet3D(x) == unet(x) + segnet(x)`` for streams with the same weights.
"""

from __future__ import annotations

import torch

from .blocks import RangeNetwork
from .segnet import SegNet
from .unet import UNet


class SegUNet3D(RangeNetwork):
    stride = 32

    def __init__(self, in_channels: int, n_classes: int, base_channels: int = 64, pad_mode: str = "zeros"):
        super().__init__(in_channels, n_classes, pad_mode)
        self.unet = UNet(in_channels, n_classes, base_channels, pad_mode)
        self.segnet = SegNet(in_channels, n_classes, base_channels, pad_mode)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.unet(x) + self.segnet(x)
