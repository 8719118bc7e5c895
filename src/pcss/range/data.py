"""Range images as training items: band selection, augmentation, normalisation, the mask band.

``RangeImages`` reads the frames a ``range_images`` job wrote (``pcss.range.frames``), one
``.npz`` per frame, and gives the items the one training loop takes
(``{"inputs": (C + 1, H, W) float32, "target": (H, W) int64}``, -1 = empty or ignored).

Augmentation acts on the un-normalised bands, seeded per (seed, epoch, frame) so that a resumed
training sees the same images as an uninterrupted one (``set_epoch``, called by
``pcss.train.fit``):

- flip: the columns mirrored, which is yaw -> -yaw, i.e. y -> -y;
- rotate: the columns rolled by s, a yaw of 2 pi s / W: x and y rotated with them; every other
  band (z, range, intensity, the eigen features, the normal's angle to the vertical) is
  invariant under a rotation about the vertical.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import torch

from pcss.range.bands import BandStats, normalise
from pcss.range.frames import RangeFrame, RangeImage, load_image


def select_bands(frame: RangeFrame | RangeImage, names: Sequence[str]) -> np.ndarray:
    """(len(names), H, W) float32 of the frame's bands, in the order asked."""
    missing = [n for n in names if n not in frame.band_names]
    if missing:
        raise ValueError(f"frame {frame.frame}: no band(s) {missing} (has {list(frame.band_names)})")
    index = [list(frame.band_names).index(n) for n in names]
    return frame.bands[index]


def augment(image: np.ndarray, labels: np.ndarray, mask: np.ndarray, names: Sequence[str],
            rng: np.random.Generator, flip: bool = True, rotate: bool = True):
    """Flip and/or rotate one frame's bands, labels and mask alike (see the module docstring)."""
    names = list(names)
    ix, iy = (names.index("x") if "x" in names else None), (names.index("y") if "y" in names else None)
    if flip and rng.random() < 0.5:
        image, labels, mask = image[..., ::-1].copy(), labels[..., ::-1].copy(), mask[..., ::-1].copy()
        if iy is not None:
            image[iy] = -image[iy]
    if rotate and rng.random() < 0.5:
        width = image.shape[-1]
        shift = int(rng.integers(1, width))
        image, labels, mask = (np.roll(a, shift, axis=-1) for a in (image, labels, mask))
        # a column's yaw grows by 2 pi shift / W, so atan2(y, x) falls by that angle
        angle = 2 * np.pi * shift / width
        c, s = np.cos(angle), np.sin(angle)
        if ix is not None and iy is not None:
            x, y = image[ix].copy(), image[iy].copy()
            image[ix], image[iy] = c * x + s * y, -s * x + c * y
    return image, labels, mask


class RangeImages(torch.utils.data.Dataset):
    """Training or evaluation items from saved range frames."""

    def __init__(self, paths: Sequence[str | Path], bands: Sequence[str], stats: BandStats | None,
                 augment: Mapping[str, bool] | None = None, seed: int = 0):
        self.paths = [Path(p) for p in paths]
        self.bands = list(bands)
        self.stats = stats                      # None: each frame with its own statistics
        self.augment = dict(augment or {})
        self.seed = int(seed)
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.paths)

    def item(self, frame: RangeFrame | RangeImage, index: int) -> dict[str, torch.Tensor]:
        image, labels, mask = select_bands(frame, self.bands), frame.labels, frame.mask
        if any(self.augment.values()):
            rng = np.random.default_rng([self.seed, self.epoch, index])
            image, labels, mask = augment(image, labels, mask, self.bands, rng, **self.augment)
        inputs = normalise(image, mask, self.stats if self.stats is not None else "frame", self.bands)
        return {"inputs": torch.from_numpy(np.ascontiguousarray(inputs)),
                "target": torch.from_numpy(np.ascontiguousarray(labels).astype(np.int64))}

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        return self.item(load_image(self.paths[index]), index)
