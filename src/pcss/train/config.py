"""The training settings of every torch model: one frozen dataclass, validated when built."""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from dataclasses import dataclass
from typing import Any, Mapping

from pcss.errors import ConfigError

OPTIMIZERS = ("sgd", "adam")
_DEVICE = re.compile(r"auto|cpu|cuda(:\d+)?")

# Settings that change where or how fast a run goes, not what it computes: a checkpoint
# written under other values of these is resumed (epochs: a finished run asked for more
# epochs goes on). Every other setting is part of the checkpoint's fingerprint.
NOT_FINGERPRINTED = frozenset({"epochs", "device", "num_workers", "threads", "channels_last"})


@dataclass(frozen=True)
class TrainConfig:
    """How ``pcss.train.fit`` trains a model.

    epochs           passes of training (each: ``steps_per_epoch`` batches, or one pass over the data)
    optimizer        "sgd" (with ``momentum``) or "adam"
    lr               learning rate of the first epoch
    momentum         SGD momentum (the thesis: 0.9); unused by Adam
    weight_decay     L2 penalty of the optimizer
    lr_decay         without ``lr_steps``: gamma of an exponential schedule, lr of epoch e =
                     lr * lr_decay ** (e - 1); with them: the factor applied at each step
    lr_steps         epochs after which the learning rate is multiplied by ``lr_decay`` (a
                     step schedule, Superpoint Graph's: [350, 400, 450] at 0.7); empty: exponential
    batch_size       items per batch (training, validation)
    steps_per_epoch  None: one pass over the training data per epoch; an int: that many batches,
                     drawn from one endless stream of reshuffles (every item once before any twice)
    seed             the seed of every random choice the loop makes (order, workers, dropout)
    device           "auto" (CUDA when torch sees a GPU), "cpu", "cuda", "cuda:N"
    amp              mixed precision (bf16 where the GPU has it, else fp16 with a GradScaler); CUDA only
    grad_clip        clip the gradients' global 2-norm to this value (None: no clipping)
    grad_clip_value  clamp every gradient element to [-value, value] (Superpoint Graph's element-wise
                     clipping at 1; None: none); applied before ``grad_clip``
    num_workers      DataLoader worker processes (0: load in the training process)
    threads          torch.set_num_threads during training on CPU (None: torch's default)
    channels_last    channels-last memory format for the model and 4-d inputs; CUDA only
    """

    epochs: int = 20
    optimizer: str = "sgd"
    lr: float = 0.001
    momentum: float = 0.9
    weight_decay: float = 0.0
    lr_decay: float = 1.0
    lr_steps: tuple[int, ...] = ()
    batch_size: int = 16
    steps_per_epoch: int | None = None
    seed: int = 0
    device: str = "auto"
    amp: bool = True
    grad_clip: float | None = None
    grad_clip_value: float | None = None
    num_workers: int = 0
    threads: int | None = None
    channels_last: bool = True

    def __post_init__(self) -> None:
        self._int("epochs", 1)
        self._choice("optimizer", OPTIMIZERS)
        self._float("lr", positive=True)
        self._float("momentum")
        if not 0.0 <= self.momentum < 1.0:
            self._bad("momentum", "must be in [0, 1)")
        self._float("weight_decay")
        if self.weight_decay < 0:
            self._bad("weight_decay", "must be >= 0")
        self._float("lr_decay", positive=True)
        if self.lr_decay > 1.0:
            self._bad("lr_decay", "must be in (0, 1] (1: a constant learning rate)")
        self._steps("lr_steps")
        self._int("batch_size", 1)
        self._int("steps_per_epoch", 1, optional=True)
        self._int("seed", 0)
        if not isinstance(self.device, str) or not _DEVICE.fullmatch(self.device):
            self._bad("device", 'must be "auto", "cpu", "cuda" or "cuda:N"')
        self._bool("amp")
        self._float("grad_clip", positive=True, optional=True)
        self._float("grad_clip_value", positive=True, optional=True)
        self._int("num_workers", 0)
        self._int("threads", 1, optional=True)
        self._bool("channels_last")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TrainConfig":
        """Build from a config mapping; an unknown key or a bad value is a ConfigError naming it."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"training settings must be a mapping, got {type(d).__name__}")
        known = [f.name for f in dataclasses.fields(cls)]
        for key in d:
            if key not in known:
                close = difflib.get_close_matches(str(key), known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ConfigError(f"unknown training setting {key!r}{hint}; known: {', '.join(known)}")
        return cls(**dict(d))

    def to_dict(self) -> dict[str, Any]:
        """The settings as JSON holds them (lists, not tuples)."""
        return {**dataclasses.asdict(self), "lr_steps": list(self.lr_steps)}

    def fingerprint(self) -> dict[str, Any]:
        """The settings that decide what training computes (see ``NOT_FINGERPRINTED``)."""
        return {k: v for k, v in self.to_dict().items() if k not in NOT_FINGERPRINTED}

    # validation helpers ------------------------------------------------------------------

    def _bad(self, name: str, problem: str) -> None:
        raise ConfigError(f"training setting {name!r} {problem}, got {getattr(self, name)!r}")

    def _int(self, name: str, minimum: int, optional: bool = False) -> None:
        value = getattr(self, name)
        if value is None and optional:
            return
        if isinstance(value, bool) or not isinstance(value, int):
            self._bad(name, "must be an integer" + (" or null" if optional else ""))
        if value < minimum:
            self._bad(name, f"must be >= {minimum}")

    def _float(self, name: str, positive: bool = False, optional: bool = False) -> None:
        value = getattr(self, name)
        if value is None and optional:
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self._bad(name, "must be a finite number" + (" or null" if optional else ""))
        if positive and value <= 0:
            self._bad(name, "must be > 0")
        object.__setattr__(self, name, float(value))

    def _steps(self, name: str) -> None:
        value = getattr(self, name)
        if not isinstance(value, (list, tuple)) or any(isinstance(v, bool) or not isinstance(v, int) for v in value):
            self._bad(name, "must be a list of epoch numbers")
        if any(v < 1 for v in value) or list(value) != sorted(set(value)):
            self._bad(name, "must be increasing epoch numbers >= 1")
        object.__setattr__(self, name, tuple(value))

    def _bool(self, name: str) -> None:
        if not isinstance(getattr(self, name), bool):
            self._bad(name, "must be true or false")

    def _choice(self, name: str, choices: tuple[str, ...]) -> None:
        if getattr(self, name) not in choices:
            self._bad(name, f"must be one of {', '.join(choices)}")
