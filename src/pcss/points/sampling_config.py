"""How a cloud becomes RandLA-Net's inputs: the sampling settings, apart from the torch data code
(``pcss.points.data``) so that the workflow's plans read them without importing torch."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

NORMALIZE = ("linear", "none")


@dataclass(frozen=True)
class SamplingConfig:
    """How a cloud becomes the network's inputs (Open3D-ML's Toronto-3D values by default)."""

    num_points: int = 65536
    k: int = 16
    ratios: tuple[int, ...] = (4, 4, 4, 4, 2)
    grid: float = 0.05
    noise: float | None = None          # std (m) added to a training patch's centre
    threshold: float = 0.5              # test: stop when every possibility exceeds it
    smoothing: float = 0.95             # test: probs = s * old + (1 - s) * new
    recenter: tuple[int, ...] = (0, 1, 2)   # the axes a patch is centred on (its mean subtracted)
    normalize: str = "linear"           # "linear": divided by its bounding box's largest side; "none"
    inference_batch: int = 4            # test: patches per network call (predict_split)
    workers: int = 1                    # cKDTree threads

    def __post_init__(self):
        if self.normalize not in NORMALIZE:
            raise ValueError(f"sampling normalize must be one of {list(NORMALIZE)}, got {self.normalize!r}")
        if not set(self.recenter) <= {0, 1, 2} or len(set(self.recenter)) != len(self.recenter):
            raise ValueError(f"sampling recenter must name distinct axes among 0, 1, 2, got {list(self.recenter)}")
        if isinstance(self.inference_batch, bool) or not isinstance(self.inference_batch, int) \
                or self.inference_batch < 1:
            raise ValueError(f"sampling inference_batch must be a positive integer (patches per network call), "
                             f"got {self.inference_batch!r}")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "SamplingConfig":
        d = dict(d)
        for key in ("ratios", "recenter"):
            if key in d:
                d[key] = tuple(int(r) for r in d[key])
        return cls(**d)

    def to_dict(self) -> dict[str, Any]:
        return {"num_points": self.num_points, "k": self.k, "ratios": list(self.ratios), "grid": self.grid,
                "noise": self.noise, "threshold": self.threshold, "smoothing": self.smoothing,
                "recenter": list(self.recenter), "normalize": self.normalize, "inference_batch": self.inference_batch}

    def min_points(self) -> int:
        """The fewest points a patch may have: its last layer must still hold k points."""
        return self.k * int(np.prod(self.ratios[:-1]))
