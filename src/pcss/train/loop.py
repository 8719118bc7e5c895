"""The one training loop of every torch model in pcss: ``fit``, and ``predict_logits`` to use a model.

Data
----
Items of the datasets are dicts ``{"inputs": Tensor | tuple[Tensor, ...], "target": LongTensor}``
(the default collate stacks them; pass ``collate_fn`` otherwise). The model is called
``model(*inputs)`` (a single tensor is passed as the one argument, a dict as keywords) and
returns logits with the classes at dim 1, (B, C, ...), against targets (B, ...). Targets equal to
``ignore_index`` (empty pixels, unlabelled points) do not count, in the loss nor in the scores.

Determinism
-----------
On the CPU a run killed after epoch k and resumed gives weights and losses bit-identical to an
uninterrupted run. That holds by construction, not by saving random states:

- the order of epoch e is a permutation drawn from a generator seeded with (seed, e) (with
  ``steps_per_epoch``: positions of one endless stream of such permutations);
- before epoch e the torch, numpy and ``random`` global generators of the training process are
  seeded from (seed, e) (dropout and anything else drawing from them), DataLoader workers from
  (seed, e, worker id);
- a dataset that augments gets its epoch: if the training dataset (or the dataset under a
  ``Subset`` / ``ConcatDataset``) has a method ``set_epoch(epoch: int)``, ``fit`` calls it before
  each epoch's loader is made (so workers see it). Such a dataset should draw the augmentation of
  item i in epoch e from its own generator seeded with ``derive_seed(its_seed, e, i)``, so that it
  does not depend on the worker or on what was drawn before;
- on the CPU ``torch.use_deterministic_algorithms(True, warn_only=True)`` holds during ``fit``
  (the previous setting comes back afterwards);
- the model's initial weights are the caller's: seed before building the model.

``fit`` therefore re-seeds the process's global generators. On CUDA, cuDNN autotuning and
atomic-add kernels make runs close but not bit-identical.

Files in ``workdir``
--------------------
``last.pt``           the checkpoint after every epoch (``pcss.train.checkpoint``); its presence
                      makes ``fit`` resume; written for another training, it is refused
``best.safetensors``  the weights of the epoch with the best validation mIoU (ties: the earlier
(+ ``best.json``)     epoch); without validation data, the last epoch's (``pcss.train.model_files``)
``history.json``      per-epoch losses, validation scores, learning rate and seconds (``History``)

Each is written atomically, ``last.pt`` first: the checkpoint is what an epoch is done by.
"""

from __future__ import annotations

import hashlib
import logging
import math
import random
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

import numpy as np
import torch
from torch.utils.data import ConcatDataset, DataLoader, Dataset, Sampler, Subset
from tqdm import tqdm

from pcss.errors import ConfigError
from pcss.io.atomic import json_safe, write_json
from pcss.results.document import read_document
from pcss.results.metrics import confusion_matrix, scores
from pcss.train.checkpoint import fingerprint, load_checkpoint, qualified_name, save_checkpoint
from pcss.train.config import TrainConfig
from pcss.train.device import Placement, pick_device, torch_settings
from pcss.train.model_files import ModelFileError, read_sidecar, save_weights

log = logging.getLogger("pcss.train")

HISTORY_FORMAT = "pcss-train-history"
HISTORY_FORMAT_VERSION = 1
LAST, BEST, HISTORY = "last.pt", "best.safetensors", "history.json"
_POSTFIX_EVERY = 10


# --- seeds and order ------------------------------------------------------------------------

def derive_seed(*parts: Any) -> int:
    """A 63-bit seed from any parts (ints, strings), the same in every process and Python run."""
    text = "\x1f".join(str(p) for p in parts)
    return int.from_bytes(hashlib.blake2b(text.encode(), digest_size=8).digest(), "little") >> 1


def _generator(*parts: Any) -> torch.Generator:
    g = torch.Generator()
    g.manual_seed(derive_seed(*parts))
    return g


def _seed_process(*parts: Any) -> None:
    seed = derive_seed(*parts)
    torch.manual_seed(seed)
    random.seed(seed)
    np.random.seed(seed % 2**32)


class _WorkerSeed:
    """worker_init_fn: seeds a DataLoader worker from (seed, role, epoch, worker id)."""

    def __init__(self, *parts: Any):
        self.parts = parts

    def __call__(self, worker_id: int) -> None:
        _seed_process(*self.parts, worker_id)


class EpochBatches(Sampler):
    """The batches (lists of indices) of one epoch.

    Pass p over the data is a permutation drawn from a generator seeded with (seed, p). Without
    ``steps``, epoch e is pass e - 1 cut into batches (the last one possibly short); with
    ``steps``, epoch e takes positions [(e - 1) S B, e S B) of the stream of passes one after
    another, so every item comes once before any comes twice.
    """

    def __init__(self, n: int, batch_size: int, seed: int, epoch: int, steps: int | None = None):
        self.n, self.batch_size, self.seed, self.epoch, self.steps = n, batch_size, seed, epoch, steps

    def __len__(self) -> int:
        return self.steps if self.steps is not None else math.ceil(self.n / self.batch_size)

    def _pass(self, p: int) -> torch.Tensor:
        return torch.randperm(self.n, generator=_generator(self.seed, "pass", p))

    def __iter__(self) -> Iterator[list[int]]:
        if self.steps is None:
            order = self._pass(self.epoch - 1)
        else:
            start = (self.epoch - 1) * self.steps * self.batch_size
            stop = start + self.steps * self.batch_size
            first, last = start // self.n, (stop - 1) // self.n
            order = torch.cat([self._pass(p) for p in range(first, last + 1)])
            order = order[start - first * self.n: stop - first * self.n]
        for i in range(0, len(order), self.batch_size):
            yield order[i: i + self.batch_size].tolist()


def _set_epoch(data: Dataset, epoch: int) -> None:
    if hasattr(data, "set_epoch"):
        data.set_epoch(epoch)
    elif isinstance(data, Subset):
        _set_epoch(data.dataset, epoch)
    elif isinstance(data, ConcatDataset):
        for part in data.datasets:
            _set_epoch(part, epoch)


def holdout(dataset: Dataset, fraction: float, seed: int) -> tuple[Subset, Subset]:
    """(training, validation) Subsets: a random ``fraction`` of the items (at least one, and at
    least one left for training) for validation, drawn from ``seed``; each part in data order."""
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0 < fraction < 1:
        raise ConfigError(f"holdout fraction must be in (0, 1), got {fraction!r}")
    n = len(dataset)
    if n < 2:
        raise ValueError(f"a holdout split needs at least 2 items, the dataset has {n}")
    n_val = min(max(math.floor(n * fraction + 0.5), 1), n - 1)
    order = torch.randperm(n, generator=_generator(seed, "holdout"))
    return (Subset(dataset, sorted(order[n_val:].tolist())),
            Subset(dataset, sorted(order[:n_val].tolist())))


# --- batches --------------------------------------------------------------------------------

def _loader(data: Dataset, place: Placement, collate_fn, num_workers: int, seed_parts: tuple,
            batch_sampler: Sampler | None = None, batch_size: int | None = None) -> DataLoader:
    kwargs: dict[str, Any] = ({"batch_sampler": batch_sampler} if batch_sampler is not None
                              else {"batch_size": batch_size, "shuffle": False})
    return DataLoader(data, collate_fn=collate_fn, num_workers=num_workers,
                      pin_memory=place.device.type == "cuda",
                      worker_init_fn=_WorkerSeed(*seed_parts) if num_workers else None,
                      generator=_generator(*seed_parts), **kwargs)


def _split(batch: Any, where: str, need_target: bool) -> tuple[Any, torch.Tensor | None]:
    if isinstance(batch, Mapping) and "inputs" in batch:
        inputs, target = batch["inputs"], batch.get("target")
    elif need_target:
        raise ValueError(f"{where}: items must be dicts {{'inputs': ..., 'target': ...}}, "
                         f"got a batch of type {type(batch).__name__}")
    else:
        inputs, target = batch, None
    if target is None:
        if need_target:
            raise ValueError(f"{where}: the batch has no 'target'")
        return inputs, None
    if not isinstance(target, torch.Tensor) or target.is_floating_point() or target.is_complex():
        raise ValueError(f"{where}: 'target' must be an integer tensor of class ids, got "
                         f"{getattr(target, 'dtype', type(target).__name__)}")
    return inputs, target.long()


def _check_target(target: torch.Tensor, n_classes: int, ignore_index: int, where: str) -> None:
    """On the CPU, before the batch goes to the device (a CUDA kernel would only assert)."""
    bad = (target != ignore_index) & ((target < 0) | (target >= n_classes))
    if bool(bad.any()):
        ids = torch.unique(target[bad])[:10].tolist()
        raise ValueError(f"{where}: target class id(s) {ids} outside 0..{n_classes - 1} and not the "
                         f"ignore id {ignore_index}")


def _call(model: torch.nn.Module, inputs: Any) -> torch.Tensor:
    if isinstance(inputs, Mapping):
        return model(**inputs)
    if isinstance(inputs, (tuple, list)):
        return model(*inputs)
    return model(inputs)


def _check_logits(logits: Any, target: torch.Tensor | None, n_classes: int | None, where: str) -> None:
    if not isinstance(logits, torch.Tensor) or logits.dim() < 2:
        raise ValueError(f"{where}: the model must return logits (B, C, ...), got "
                         f"{getattr(logits, 'shape', type(logits).__name__)}")
    if n_classes is not None and logits.shape[1] != n_classes:
        raise ValueError(f"{where}: the model returns {logits.shape[1]} classes at dim 1, "
                         f"n_classes is {n_classes}")
    if target is not None and (logits.shape[0] != target.shape[0] or logits.shape[2:] != target.shape[1:]):
        raise ValueError(f"{where}: logits {tuple(logits.shape)} do not fit targets "
                         f"{tuple(target.shape)} (expected (B, C, ...) against (B, ...))")


def _inference(model: torch.nn.Module, loader: DataLoader, place: Placement, where: str,
               n_classes: int | None = None, ignore_index: int = -1,
               need_target: bool = False) -> Iterator[tuple[torch.Tensor, torch.Tensor | None]]:
    """(float32 logits on the device, target on the CPU or None) per batch, in eval mode."""
    model.eval()
    with torch.inference_mode():
        for i, batch in enumerate(loader):
            inputs, target = _split(batch, where, need_target)
            if target is not None and n_classes is not None:
                _check_target(target, n_classes, ignore_index, where)
            with place.autocast():
                logits = _call(model, place.move(inputs))
            if i == 0:
                _check_logits(logits, target, n_classes, where)
            yield logits.float(), target


def predict_logits(model: torch.nn.Module, data: Dataset, *, batch_size: int,
                   device: str | torch.device = "auto", amp: bool = True, collate_fn=None,
                   num_workers: int = 0) -> Iterator[torch.Tensor]:
    """float32 CPU logits, one tensor per batch, in data order.

    The model goes to the device and into eval mode; inference mode, autocast on CUDA (``amp``).
    Items are dicts with "inputs" (a "target", if there, is not used) or the inputs themselves.
    The device is checked when called; the batches are computed as they are taken.
    """
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise ValueError(f"batch_size must be a positive integer, got {batch_size!r}")
    place = Placement.for_device(pick_device(device), amp)
    place.model(model)
    loader = _loader(data, place, collate_fn, num_workers, ("predict",), batch_size=batch_size)
    return (logits.cpu() for logits, _ in _inference(model, loader, place, "prediction"))


# --- history --------------------------------------------------------------------------------

@dataclass
class History:
    """What a training did, epoch by epoch (the content of ``history.json``)."""

    epochs: list[dict]
    best_epoch: int
    best_val_miou: float | None
    workdir: Path
    config: dict = field(default_factory=dict)
    device: str = ""

    @property
    def best_weights(self) -> Path:
        return self.workdir / BEST

    @property
    def last_checkpoint(self) -> Path:
        return self.workdir / LAST

    @property
    def train_seconds(self) -> float:
        """Every epoch's seconds (training and validation), over all the processes that ran them."""
        return float(sum(row["seconds"] for row in self.epochs))

    @property
    def train_losses(self) -> list[float]:
        return [row["train_loss"] for row in self.epochs]

    def to_dict(self) -> dict[str, Any]:
        return json_safe({"format": HISTORY_FORMAT, "format_version": HISTORY_FORMAT_VERSION,
                          "epochs": self.epochs, "best_epoch": self.best_epoch,
                          "best_val_miou": self.best_val_miou, "config": self.config,
                          "device": self.device})

    def write(self) -> Path:
        return write_json(self.workdir / HISTORY, self.to_dict())

    @classmethod
    def read(cls, path: str | Path) -> "History":
        """The history in ``path`` (a history.json); ValueError naming the file if it is not one."""
        path = Path(path)
        doc = read_document(path, HISTORY_FORMAT, HISTORY_FORMAT_VERSION, "training history", run_keys=False)
        return cls(epochs=list(doc["epochs"]), best_epoch=doc["best_epoch"],
                   best_val_miou=doc["best_val_miou"], workdir=path.parent,
                   config=dict(doc.get("config") or {}), device=str(doc.get("device", "")))


# --- training -------------------------------------------------------------------------------

def _optimizer(model: torch.nn.Module, config: TrainConfig) -> torch.optim.Optimizer:
    params = [p for p in model.parameters() if p.requires_grad]
    if not params:
        raise ValueError("the model has no trainable parameters")
    if config.optimizer == "adam":
        return torch.optim.Adam(params, lr=config.lr, weight_decay=config.weight_decay)
    return torch.optim.SGD(params, lr=config.lr, momentum=config.momentum, weight_decay=config.weight_decay)


def _scheduler(optimizer: torch.optim.Optimizer, config: TrainConfig):
    """Stepped once after every epoch: at the ``lr_steps`` (×``lr_decay`` each), else exponential."""
    if config.lr_steps:
        return torch.optim.lr_scheduler.MultiStepLR(optimizer, milestones=list(config.lr_steps),
                                                    gamma=config.lr_decay)
    return torch.optim.lr_scheduler.ExponentialLR(optimizer, gamma=config.lr_decay)


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


@dataclass
class _Run:
    """Everything one ``fit`` call works with."""

    model: torch.nn.Module
    loss: Callable[[torch.Tensor, torch.Tensor], torch.Tensor]
    config: TrainConfig
    place: Placement
    workdir: Path
    n_classes: int
    ignore_index: int
    collate_fn: Any
    progress: bool
    describe: str
    sidecar: dict
    optimizer: torch.optim.Optimizer = None
    scheduler: Any = None
    scaler: Any = None
    history: list = field(default_factory=list)
    best_epoch: int | None = None
    best_val_miou: float | None = None
    expected: dict = field(default_factory=dict)     # the fingerprint a checkpoint must have

    def label(self, epoch: int) -> str:
        return f"{self.describe + ' ' if self.describe else ''}epoch {epoch}/{self.config.epochs}"

    def result(self) -> History:
        return History(epochs=self.history, best_epoch=self.best_epoch, best_val_miou=self.best_val_miou,
                       workdir=self.workdir, config=self.config.to_dict(), device=str(self.place.device))

    def train_epoch(self, data: Dataset, epoch: int) -> float:
        cfg = self.config
        _seed_process(cfg.seed, "epoch", epoch)
        _set_epoch(data, epoch)
        batches = EpochBatches(len(data), cfg.batch_size, cfg.seed, epoch, cfg.steps_per_epoch)
        loader = _loader(data, self.place, self.collate_fn, cfg.num_workers, (cfg.seed, "train", epoch),
                         batches)
        where = f"{self.label(epoch)}, training"
        self.model.train()
        total = torch.zeros((), dtype=torch.float64, device=self.place.device)
        with tqdm(total=len(batches), desc=self.label(epoch), file=sys.stderr, disable=not self.progress,
                  unit="batch", dynamic_ncols=True) as bar:
            for step, batch in enumerate(loader, 1):
                inputs, target = _split(batch, where, need_target=True)
                _check_target(target, self.n_classes, self.ignore_index, where)
                inputs, target = self.place.move(inputs), self.place.move(target)
                self.optimizer.zero_grad(set_to_none=True)
                with self.place.autocast():
                    logits = _call(self.model, inputs)
                    if step == 1:
                        _check_logits(logits, target, self.n_classes, where)
                    value = self.loss(logits, target)
                self.scaler.scale(value).backward()
                if cfg.grad_clip is not None or cfg.grad_clip_value is not None:
                    self.scaler.unscale_(self.optimizer)
                if cfg.grad_clip_value is not None:
                    torch.nn.utils.clip_grad_value_(self.model.parameters(), cfg.grad_clip_value)
                if cfg.grad_clip is not None:
                    torch.nn.utils.clip_grad_norm_(self.model.parameters(), cfg.grad_clip)
                self.scaler.step(self.optimizer)
                self.scaler.update()
                total += value.detach().double()
                if step % _POSTFIX_EVERY == 0 or step == len(batches):
                    running = total.item() / step
                    if not math.isfinite(running):
                        raise FloatingPointError(
                            f"{where}: the loss is {running} after batch {step}; lower the learning "
                            "rate, check the inputs for NaN, or train without amp")
                    bar.set_postfix(loss=f"{running:.4f}")
                bar.update()
        return total.item() / len(batches)

    def validate(self, data: Dataset, epoch: int) -> tuple[float, float | None]:
        """The mean loss over items and the mIoU of one confusion matrix over all of them."""
        cfg = self.config
        loader = _loader(data, self.place, self.collate_fn, cfg.num_workers, (cfg.seed, "val", epoch),
                         batch_size=cfg.batch_size)
        cm = np.zeros((self.n_classes, self.n_classes), np.int64)
        loss_sum, items = 0.0, 0
        for logits, target in _inference(self.model, loader, self.place, f"{self.label(epoch)}, validation",
                                         self.n_classes, self.ignore_index, need_target=True):
            loss_sum += float(self.loss(logits, self.place.move(target))) * len(target)
            items += len(target)
            predicted = logits.argmax(dim=1).cpu().numpy()
            cm += confusion_matrix(target.numpy(), predicted, self.n_classes, ignore=self.ignore_index)
        return loss_sum / items, _finite(scores(cm)["mean_iou"])

    def save(self, epoch: int, improved: bool) -> None:
        save_checkpoint(self.workdir / LAST, epoch=epoch, model=self.model, optimizer=self.optimizer,
                        scheduler=self.scheduler, scaler=self.scaler, history=self.history,
                        best_epoch=self.best_epoch, best_val_miou=self.best_val_miou,
                        fingerprint=self.expected)
        if improved:
            self.write_best()
        self.result().write()

    def write_best(self) -> None:
        training = {"epoch": self.best_epoch, "val_miou": self.best_val_miou,
                    "config": self.config.to_dict(), "n_classes": self.n_classes,
                    "ignore_index": self.ignore_index}
        side = {"architecture": qualified_name(self.model), "n_classes": self.n_classes,
                **self.sidecar, "training": training}
        save_weights(self.workdir / BEST, self.model.state_dict(), side)

    def resume(self, payload: dict) -> int:
        """Load a checkpoint; the number of epochs it holds."""
        done = int(payload["epoch"])
        if done > self.config.epochs:
            raise ConfigError(f"{self.workdir / LAST}: holds {done} trained epochs, the config asks for "
                              f"{self.config.epochs}; delete the folder {self.workdir} to train again, "
                              "or ask for at least as many epochs")
        self.model.load_state_dict(payload["model"])
        self.optimizer.load_state_dict(payload["optimizer"])
        self.scheduler.load_state_dict(payload["scheduler"])
        if payload["scaler"] and self.scaler.is_enabled():
            self.scaler.load_state_dict(payload["scaler"])
        self.history = list(payload["history"])
        self.best_epoch, self.best_val_miou = payload["best_epoch"], payload["best_val_miou"]
        self._repair_best(done)
        if not (self.workdir / HISTORY).is_file():
            self.result().write()
        return done

    def _repair_best(self, done: int) -> None:
        """A kill between ``last.pt`` and ``best.safetensors`` leaves the best file behind by one
        epoch, whose weights are then the checkpoint's: write them."""
        try:
            written = read_sidecar(self.workdir / BEST).get("training", {}).get("epoch")
        except ModelFileError:
            written = None
        if written == self.best_epoch:
            return
        if self.best_epoch == done:
            self.write_best()
        else:
            log.warning("%s holds epoch %s, but the best epoch was %s; delete the folder %s to train again",
                        self.workdir / BEST, written, self.best_epoch, self.workdir)


def fit(model: torch.nn.Module, train_data: Dataset, val_data: Dataset | None, *,
        loss: Callable[[torch.Tensor, torch.Tensor], torch.Tensor], config: TrainConfig,
        workdir: str | Path, n_classes: int, ignore_index: int = -1, collate_fn=None,
        progress: bool = True, describe: str = "", sidecar: Mapping[str, Any] | None = None) -> History:
    """Train ``model`` on ``train_data`` for ``config.epochs`` epochs, resuming from ``workdir``.

    Each epoch trains (a tqdm bar on stderr unless ``progress=False``, postfix = running loss),
    then, with ``val_data``, computes the validation loss (mean over items) and the mIoU of one
    confusion matrix over all validation elements (argmax of the logits, ``ignore_index``
    left out), logs ``epoch 3/20 loss 0.812 val mIoU 0.412 (12.3 s)`` on the logger
    ``pcss.train``, and writes ``last.pt``, ``best.safetensors`` (+ ``best.json``, the sidecar:
    the architecture's class name, ``n_classes``, the caller's ``sidecar`` keys and the
    ``training`` record) and ``history.json`` into ``workdir`` (see the module docstring).

    A ``workdir`` holding ``last.pt`` is resumed from the next epoch, or, when all epochs are
    done, returned as it is (the model gets the last epoch's weights). A ``last.pt`` written by
    another training (settings other than epochs/device/num_workers/threads/channels_last, model
    class or parameter shapes, loss, classes, numbers of items) is a ConfigError naming the file.

    After ``fit`` the model holds the last epoch's weights; the best are in
    ``History.best_weights``. ``loss`` (e.g. ``WeightedCrossEntropy``) gets the logits and the
    targets on the device; a loss that is a Module is moved there.
    """
    if not isinstance(config, TrainConfig):
        raise TypeError(f"config must be a TrainConfig, got {type(config).__name__}")
    if len(train_data) == 0:
        raise ValueError("the training data is empty")
    if val_data is not None and len(val_data) == 0:
        raise ValueError("the validation data is empty (pass None to train without validation)")
    if isinstance(n_classes, bool) or not isinstance(n_classes, int) or n_classes < 1:
        raise ValueError(f"n_classes must be a positive integer, got {n_classes!r}")
    if sidecar is not None and "training" in sidecar:
        raise ValueError("sidecar key 'training' is written by fit itself")
    device = pick_device(config.device)
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    run = _Run(model, loss, config, Placement.for_device(device, config.amp, config.channels_last),
               workdir, n_classes, int(ignore_index), collate_fn, progress, describe, dict(sidecar or {}))
    with torch_settings(device, config.threads):
        return _fit(run, train_data, val_data)


def _fit(run: _Run, train_data: Dataset, val_data: Dataset | None) -> History:
    cfg = run.config
    run.place.model(run.model)
    if isinstance(run.loss, torch.nn.Module):
        run.loss.to(run.place.device)
    run.optimizer = _optimizer(run.model, cfg)
    run.scheduler = _scheduler(run.optimizer, cfg)
    run.scaler = torch.amp.GradScaler(run.place.device.type, enabled=run.place.needs_scaler)
    items = {"train": len(train_data), "val": 0 if val_data is None else len(val_data)}
    run.expected = fingerprint(cfg, run.model, run.loss, run.n_classes, run.ignore_index, items)
    start = 1
    if (run.workdir / LAST).exists():
        done = run.resume(load_checkpoint(run.workdir / LAST, run.expected))
        if done == cfg.epochs:
            log.info("%s: already trained (%d epochs)", run.workdir, done)
            return run.result()
        start = done + 1
        log.info("resuming from epoch %d/%d (%s holds %d epochs)", start, cfg.epochs, run.workdir / LAST, done)
    else:
        log.info("%straining on %s: %d items, %d validation items, %d epochs into %s",
                 f"{run.describe}: " if run.describe else "", run.place.device, items["train"], items["val"],
                 cfg.epochs, run.workdir)
    for epoch in range(start, cfg.epochs + 1):
        began = time.perf_counter()
        lr = run.optimizer.param_groups[0]["lr"]
        train_loss = run.train_epoch(train_data, epoch)
        val_loss = val_miou = None
        if val_data is not None:
            val_loss, val_miou = run.validate(val_data, epoch)
        run.scheduler.step()
        seconds = time.perf_counter() - began
        run.history.append({"epoch": epoch, "train_loss": train_loss, "val_loss": val_loss,
                            "val_miou": val_miou, "lr": lr, "seconds": round(seconds, 3)})
        improved = (run.best_epoch is None or val_data is None
                    or (val_miou is not None and (run.best_val_miou is None or val_miou > run.best_val_miou)))
        if improved:
            run.best_epoch, run.best_val_miou = epoch, val_miou
        run.save(epoch, improved)
        scores_text = "" if val_data is None else (
            f" val mIoU {val_miou:.3f}" if val_miou is not None else " val mIoU n/a")
        log.info("%sepoch %d/%d loss %.3f%s (%.1f s)", f"{run.describe}: " if run.describe else "",
                 epoch, cfg.epochs, train_loss, scores_text, seconds)
    return run.result()
