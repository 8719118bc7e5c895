"""Tiny synthetic range-image-like data and a tiny conv net for the training loop's tests.

Each item is a 2-band 8 x 8 image; a pixel's class is set by its first band (< -0.4: 0,
> 0.4: 2, else 1) and pixels whose second band is above 1.5 are ignored (-1). The dataset can
flip its items (augmentation seeded per (epoch, index) through ``set_epoch``) and can swap
classes 0 and 2 from a given epoch on, to make validation scores fall on purpose.
"""

from __future__ import annotations

import pytest
import torch

from pcss.train import derive_seed

N_CLASSES = 3


class Bands(torch.utils.data.Dataset):
    def __init__(self, n: int, seed: int = 0, augment: bool = False, swap_from_epoch: int | None = None,
                 fail_at_epoch: int | None = None, size: int = 8):
        g = torch.Generator().manual_seed(seed)
        self.x = torch.randn(n, 2, size, size, generator=g)
        b0, b1 = self.x[:, 0], self.x[:, 1]
        y = torch.ones(n, size, size, dtype=torch.long)
        y[b0 < -0.4] = 0
        y[b0 > 0.4] = 2
        y[b1 > 1.5] = -1
        self.y = y
        self.seed, self.augment = seed, augment
        self.swap_from_epoch, self.fail_at_epoch = swap_from_epoch, fail_at_epoch
        self.epoch = 0
        self.epochs_seen: list[int] = []
        self.reads = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch
        self.epochs_seen.append(epoch)

    def __len__(self) -> int:
        return len(self.x)

    def __getitem__(self, i: int) -> dict:
        if self.fail_at_epoch is not None and self.epoch == self.fail_at_epoch:
            raise KeyboardInterrupt(f"killed in epoch {self.epoch}")
        self.reads += 1
        x, y = self.x[i], self.y[i].clone()
        if self.augment:
            g = torch.Generator().manual_seed(derive_seed(self.seed, self.epoch, i))
            if torch.rand((), generator=g) < 0.5:
                x, y = x.flip(-1), y.flip(-1)
        if self.swap_from_epoch is not None and self.epoch >= self.swap_from_epoch:
            y = torch.where(y == 0, 2, torch.where(y == 2, 0, y))
        return {"inputs": x, "target": y}


class TinyNet(torch.nn.Module):
    def __init__(self, width: int = 8, dropout: float = 0.1):
        super().__init__()
        self.body = torch.nn.Sequential(
            torch.nn.Conv2d(2, width, 3, padding=1), torch.nn.BatchNorm2d(width), torch.nn.ReLU(),
            torch.nn.Dropout2d(dropout), torch.nn.Conv2d(width, N_CLASSES, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


def make_net(seed: int = 0, **kwargs) -> TinyNet:
    torch.manual_seed(seed)
    return TinyNet(**kwargs)


@pytest.fixture
def bands():
    return Bands


@pytest.fixture
def net():
    return make_net
