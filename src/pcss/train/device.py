"""Where a model runs and how: the device, mixed precision, memory format, moving batches."""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Any, Iterator

import torch

from pcss.errors import ConfigError


def pick_device(spec: str | torch.device = "auto") -> torch.device:
    """"auto": CUDA when torch sees a GPU, else the CPU; "cpu", "cuda", "cuda:N" as asked.

    Asking for a GPU that is not there is a ConfigError (not a silent fall-back to the CPU).
    """
    if isinstance(spec, torch.device):
        spec = str(spec)
    if spec == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(spec)
    except (RuntimeError, TypeError) as exc:
        raise ConfigError(f"device {spec!r}: not a device ({exc}); use auto, cpu, cuda or cuda:N") from None
    if device.type == "cpu":
        return device
    if device.type != "cuda":
        raise ConfigError(f"device {spec!r}: pcss trains on cpu or cuda only")
    if not torch.cuda.is_available():
        raise ConfigError(f"device {spec!r}: torch sees no CUDA GPU here (use device: auto or cpu)")
    if device.index is not None and device.index >= torch.cuda.device_count():
        raise ConfigError(f"device {spec!r}: there are {torch.cuda.device_count()} CUDA GPU(s), "
                          f"numbered 0..{torch.cuda.device_count() - 1}")
    return device


@dataclass(frozen=True)
class Placement:
    """A device with the precision and memory format used on it."""

    device: torch.device
    amp_dtype: torch.dtype | None = None     # None: full precision
    channels_last: bool = False

    @classmethod
    def for_device(cls, device: torch.device, amp: bool, channels_last: bool = True) -> "Placement":
        """On CUDA: bf16 autocast where the GPU has it, else fp16; channels-last. On CPU: neither."""
        if device.type != "cuda":
            return cls(device)
        dtype = None
        if amp:
            with torch.cuda.device(device):
                dtype = torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
        return cls(device, dtype, channels_last)

    @property
    def needs_scaler(self) -> bool:
        """fp16 gradients underflow without loss scaling; bf16 has fp32's range."""
        return self.amp_dtype == torch.float16

    def autocast(self) -> contextlib.AbstractContextManager:
        if self.amp_dtype is None:
            return contextlib.nullcontext()
        return torch.autocast(device_type=self.device.type, dtype=self.amp_dtype)

    def model(self, model: torch.nn.Module) -> torch.nn.Module:
        model.to(self.device)
        if self.channels_last:
            model.to(memory_format=torch.channels_last)
        return model

    def move(self, value: Any) -> Any:
        """Tensors (also inside tuples, lists, dicts) onto the device; anything else as it is."""
        if isinstance(value, torch.Tensor):
            value = value.to(self.device, non_blocking=self.device.type == "cuda")
            if self.channels_last and value.dim() == 4 and value.is_floating_point():
                value = value.contiguous(memory_format=torch.channels_last)
            return value
        if isinstance(value, dict):
            return {k: self.move(v) for k, v in value.items()}
        if isinstance(value, tuple) and hasattr(value, "_fields"):    # a namedtuple
            return type(value)(*(self.move(v) for v in value))
        if isinstance(value, (list, tuple)):
            return type(value)(self.move(v) for v in value)
        return value


@contextlib.contextmanager
def torch_settings(device: torch.device, threads: int | None = None) -> Iterator[None]:
    """Deterministic algorithms and ``threads`` on the CPU, cuDNN autotuning on CUDA; the
    previous global settings come back afterwards."""
    previous = (torch.are_deterministic_algorithms_enabled(),
                torch.is_deterministic_algorithms_warn_only_enabled(),
                torch.get_num_threads(), torch.backends.cudnn.benchmark)
    try:
        if device.type == "cpu":
            torch.use_deterministic_algorithms(True, warn_only=True)
            if threads is not None:
                torch.set_num_threads(threads)
        else:
            torch.backends.cudnn.benchmark = True
        yield
    finally:
        torch.use_deterministic_algorithms(previous[0], warn_only=previous[1])
        if torch.get_num_threads() != previous[2]:
            torch.set_num_threads(previous[2])
        torch.backends.cudnn.benchmark = previous[3]
