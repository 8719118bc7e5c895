"""RandLA-Net's data: a split's subset tables as one cloud, its training samples, its test pass.

- ``read_split``: the core points of every tile of a subset's split directory (the ranking
  stage's ``results/subsets/<dataset>/<split>/<subset>/``: a Parquet per tile and a manifest)
  as one ``Cloud``: xyz as stored (relative to the tiles' offset), the subset's other columns as
  float32 features (RGB as stored, 0-255; an undefined geometric feature becomes 0), the labels.
  Buffer points are left out: each is some other tile's core point.
- ``TrainingSamples``: the grid-subsampled cloud's training items for ``pcss.train.fit``. Epoch
  e's patches come from a spatially regular sampler seeded with (seed, e) (the possibilities
  restart each epoch, so an epoch depends on nothing before it and a resumed training draws the
  same patches); item i is patch i with its layer indices, made in the data loader.
- ``sample_inputs``: one patch as the network's inputs, as Open3D-ML 0.20's RandLA-Net makes
  them with its Toronto-3D configuration (``augment: {recenter: {dim: [0, 1, 2]}, normalize:
  {points: {method: linear}}}``, applied in place in ``RandLANet.transform`` for every split):
  the patch's points minus their mean in x, y and z, divided by the largest side of their
  bounding box, features = [those coordinates, columns], and the per-layer neighbour, pooling
  and up-sampling indices on them. Absolute position, height included, never reaches the
  network: a cloud moved by any offset gets the same inputs. ``SamplingConfig.recenter`` /
  ``normalize`` choose otherwise (a measured variant, not the default).
- ``FeatureScaling``: the geometric feature columns standardised with the training split's
  mean and standard deviation, stored in the model, so that every cloud the model meets is fed
  values on the training's scale. Colours and intensity stay as stored (the reference feeds
  RGB as 0-255).
- ``predict_split``: the test pass over a whole cloud: grid sub-sampling, the sampler without
  noise, probabilities smoothed over passes until every point's possibility passes the threshold,
  then every original point labelled from its nearest subsampled point.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pyarrow.parquet as pq
import torch
from torch.utils.data import Dataset, default_collate

from pcss.errors import CloudFormatError
from pcss.io.atomic import atomic_path
from pcss.io.canonical import metadata
from pcss.points.sampling_config import NORMALIZE, SamplingConfig  # noqa: F401 (re-exported)
from pcss.points.sampling import (GridSample, SpatiallyRegularSampler, VotingAccumulator, grid_subsample,
                                  layer_indices, nearest, predict_batches)
from pcss.train import derive_seed
from pcss.train.device import Placement

log = logging.getLogger(__name__)
XYZ = ("x", "y", "z")
CORE = "core"
# Subset columns fed as stored, as the reference feeds them (RGB 0-255): every other column is a
# geometric feature, standardised (FeatureScaling).
AS_STORED = ("r", "g", "b", "red", "green", "blue", "intensity")


@dataclass
class Cloud:
    xyz: np.ndarray                 # (N, 3) float32, relative to the tiles' offset
    features: np.ndarray            # (N, F) float32, the subset's columns other than x, y, z
    labels: np.ndarray              # (N,) int64, -1 = unlabelled
    columns: list[str]              # the feature columns, in order
    class_names: list[str]
    offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    source: str = ""

    def __len__(self) -> int:
        return len(self.xyz)


# --------------------------------------------------------------------------- reading

def read_split(subset_dir: str | Path, label: str = "class") -> Cloud:
    """The core points of every tile listed in ``subset_dir/manifest.json``, as one cloud."""
    manifest_path = Path(subset_dir) / "manifest.json"
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, ValueError) as exc:
        raise CloudFormatError(manifest_path, f"not a readable subset manifest ({exc})") from None
    parts, columns, class_names, offset = [], None, None, None
    for entry in manifest["tiles"]:
        table_path = _resolve(entry["table"], manifest_path)
        table = pq.read_table(table_path)
        meta = metadata(table)
        names = [c for c in table.column_names if c not in (*XYZ, label, CORE)]
        if columns is None:
            columns, class_names, offset = names, _class_names(meta, table_path), meta.get("offset", [0, 0, 0])
        elif names != columns:
            raise CloudFormatError(table_path, f"columns {names} differ from the split's first tile's {columns}")
        missing = [c for c in (*XYZ, label) if c not in table.column_names]
        if missing:
            raise CloudFormatError(table_path, f"subset table lacks column(s) {missing}")
        keep = np.asarray(table.column(CORE)).astype(bool) if CORE in table.column_names else slice(None)
        xyz = np.column_stack([np.asarray(table.column(c), np.float64)[keep] for c in XYZ])
        feats = np.column_stack([np.asarray(table.column(c), np.float32)[keep] for c in names]) if names \
            else np.zeros((len(xyz), 0), np.float32)
        parts.append((xyz, feats, np.asarray(table.column(label), np.int64)[keep]))
    if not parts:
        raise CloudFormatError(manifest_path, "the subset manifest lists no tiles")
    xyz = np.concatenate([p[0] for p in parts]).astype(np.float32)
    if not np.isfinite(xyz).all():
        raise CloudFormatError(manifest_path, f"{int((~np.isfinite(xyz)).any(axis=1).sum())} points with "
                                              "non-finite coordinates")
    features = np.concatenate([p[1] for p in parts])
    features = np.where(np.isfinite(features), features, np.float32(0.0))
    return Cloud(xyz, features, np.concatenate([p[2] for p in parts]), list(columns), list(class_names),
                 [float(v) for v in offset], str(subset_dir))


def split_tiles(subset_dir: str | Path) -> list[str]:
    """The tile ids (file stems) of a subset's split directory, in ``read_split``'s order."""
    manifest_path = Path(subset_dir) / "manifest.json"
    try:
        return [Path(entry["tile"]).stem for entry in json.loads(manifest_path.read_text())["tiles"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CloudFormatError(manifest_path, f"not a readable subset manifest ({exc})") from None


def _resolve(path: str, manifest: Path) -> Path:
    p = Path(path)
    return p if p.is_absolute() or p.exists() else manifest.parent / p.name


def _class_names(meta: Mapping[str, Any], where) -> list[str]:
    names = meta.get("class_names")
    if not names:
        raise CloudFormatError(where, "subset table has no class_names in its pcss metadata")
    return list(names)


@dataclass(frozen=True)
class FeatureScaling:
    """Per-column (value - mean) / std of the geometric feature columns, from training data."""

    columns: tuple[str, ...]           # every feature column of the model, in order
    mean: tuple[float, ...]            # 0 for a column fed as stored
    std: tuple[float, ...]             # 1 for a column fed as stored

    @classmethod
    def fit(cls, clouds: Sequence[Cloud], as_stored: Sequence[str] = AS_STORED,
            fixed: Mapping[str, tuple[float, float]] | None = None) -> "FeatureScaling":
        """Standardise every column but those ``as_stored`` (mean 0, std 1) and those with a
        ``fixed`` (mean, std); a constant column gets std 1."""
        columns = list(clouds[0].columns)
        values = np.concatenate([c.features for c in clouds]).astype(np.float64)
        mean, std = values.mean(axis=0) if len(values) else 0.0, values.std(axis=0) if len(values) else 1.0
        stored = np.array([c in as_stored for c in columns], bool)
        mean = np.where(stored, 0.0, mean)
        std = np.where(stored | ~(np.asarray(std) > 0), 1.0, std)
        fixed = fixed or {}
        mean = [fixed[c][0] if c in fixed else m for c, m in zip(columns, np.broadcast_to(mean, len(columns)))]
        std = [fixed[c][1] if c in fixed else v for c, v in zip(columns, np.broadcast_to(std, len(columns)))]
        return cls(tuple(columns), tuple(float(v) for v in mean), tuple(float(v) for v in std))

    def apply(self, cloud: Cloud) -> Cloud:
        if list(cloud.columns) != list(self.columns):
            raise ValueError(f"{cloud.source}: columns {cloud.columns} are not the scaling's {list(self.columns)}")
        if not self.columns:
            return cloud
        scaled = (cloud.features - np.asarray(self.mean, np.float32)) / np.asarray(self.std, np.float32)
        return replace(cloud, features=scaled.astype(np.float32))

    def to_dict(self) -> dict[str, Any]:
        return {"columns": list(self.columns), "mean": list(self.mean), "std": list(self.std)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "FeatureScaling":
        columns, mean, std = list(d["columns"]), [float(v) for v in d["mean"]], [float(v) for v in d["std"]]
        if not len(columns) == len(mean) == len(std) or not all(np.isfinite(mean + std)) or min(std, default=1) <= 0:
            raise ValueError(f"feature scaling: {len(columns)} columns, {len(mean)} means and {len(std)} "
                             "standard deviations, each finite and the deviations positive, expected")
        return cls(tuple(columns), tuple(mean), tuple(std))


# --------------------------------------------------------------------------- items

def patch_coordinates(xyz: np.ndarray, cfg: SamplingConfig) -> np.ndarray:
    """A patch's coordinates as the network sees them (module docstring), float32."""
    out = np.asarray(xyz, np.float64).copy()
    axes = list(cfg.recenter)
    if axes:
        out[:, axes] -= out[:, axes].mean(axis=0)
    if cfg.normalize == "linear":
        out -= out.mean(axis=0)
        side = float((out.max(axis=0) - out.min(axis=0)).max()) if len(out) else 0.0
        out /= side if side > 0 else 1.0
    return out.astype(np.float32)


def sample_inputs(xyz: np.ndarray, features: np.ndarray, cfg: SamplingConfig):
    """One patch (its points' xyz (n, 3), features (n, F)) as tensors: (features (n, 3 + F),
    coords, neighbours, pool, upsample), on ``patch_coordinates``."""
    centred = patch_coordinates(xyz, cfg)
    layers = layer_indices(centred, k=cfg.k, ratios=cfg.ratios, workers=cfg.workers)
    feats = np.concatenate([centred, features.astype(np.float32)], axis=1)
    return (torch.from_numpy(feats), [torch.from_numpy(a) for a in layers.xyz],
            [torch.from_numpy(a) for a in layers.neighbours], [torch.from_numpy(a) for a in layers.pool],
            [torch.from_numpy(a) for a in layers.upsample])


class TrainingSamples(Dataset):
    """``items`` patches per epoch of a grid-subsampled cloud (see the module docstring)."""

    def __init__(self, sub: GridSample, items: int, cfg: SamplingConfig, seed: int = 0):
        if items < 1:
            raise ValueError(f"items per epoch must be >= 1, got {items}")
        if len(sub.xyz) < cfg.min_points():
            raise ValueError(f"{len(sub.xyz)} points after the {cfg.grid} m grid: a patch needs at least "
                             f"{cfg.min_points()} (k = {cfg.k} at the last of the layers {list(cfg.ratios)})")
        self.sub, self.items, self.cfg, self.seed = sub, int(items), cfg, int(seed)
        self.features = sub.features if sub.features is not None else np.zeros((len(sub.xyz), 0), np.float32)
        self.epoch, self.patches = None, []

    def __len__(self) -> int:
        return self.items

    def set_epoch(self, epoch: int) -> None:
        if epoch == self.epoch:
            return
        sampler = SpatiallyRegularSampler(self.sub.xyz, self.cfg.num_points, seed=derive_seed(self.seed, epoch),
                                          noise=self.cfg.noise, workers=self.cfg.workers)
        self.patches = [sampler.next()[0] for _ in range(self.items)]
        self.epoch = epoch

    def __getitem__(self, index: int) -> dict[str, Any]:
        if self.epoch is None:
            self.set_epoch(1)
        return patch_item(self.sub, self.features, self.patches[index], self.cfg)


def patch_item(sub: GridSample, features: np.ndarray, idx: np.ndarray, cfg: SamplingConfig) -> dict[str, Any]:
    """The training loop's item of one patch: its inputs and its points' labels."""
    return {"inputs": sample_inputs(sub.xyz[idx], features[idx], cfg),
            "target": torch.from_numpy(sub.labels[idx].astype(np.int64))}


def subsample(cloud: Cloud, cfg: SamplingConfig) -> GridSample:
    return grid_subsample(cloud.xyz, cloud.features, cloud.labels, cell=cfg.grid)


# --------------------------------------------------------------------------- test pass

def predict_split(model: torch.nn.Module, cloud: Cloud, cfg: SamplingConfig, *, device="cpu", seed: int = 0,
                  progress: bool | Callable = False) -> tuple[np.ndarray, dict[str, Any]]:
    """(per-point labels (N,) int64 of every original point, info) for the whole cloud.

    The network takes ``cfg.inference_batch`` patches per call, under autocast on CUDA
    (``pcss.train.device.Placement``), the probabilities softmaxed in float32; the
    patches and the order of their votes are the one-patch loop's (``predict_batches``), so the
    labels do not depend on the batch. Patches are prepared ahead of the network in
    ``_prepare_threads`` threads.
    """
    place = Placement.for_device(torch.device(device), amp=True, channels_last=False)
    sub = subsample(cloud, cfg)
    feats = sub.features if sub.features is not None else np.zeros((len(sub.xyz), 0), np.float32)
    sampler = SpatiallyRegularSampler(sub.xyz, cfg.num_points, seed=seed, workers=cfg.workers)
    votes = VotingAccumulator(len(sub.xyz), model.n_classes, smoothing=cfg.smoothing)
    model = place.model(model).eval()
    threads = _prepare_threads(cfg, place.device)
    patch_cfg = replace(cfg, workers=1) if threads else cfg    # one k-d tree thread per preparing thread

    def prepare(idx: np.ndarray):
        return sample_inputs(sub.xyz[idx], feats[idx], patch_cfg)

    def run(patches: list) -> np.ndarray:
        inputs = place.move(default_collate(patches))
        with torch.inference_mode(), place.autocast():
            logits = model(*inputs)
        return torch.softmax(logits.float(), dim=1).transpose(1, 2).cpu().numpy()

    steps = predict_batches(sampler, votes, prepare, run, batch=cfg.inference_batch, threads=threads,
                            threshold=cfg.threshold, progress=progress)
    labels = votes.labels()[nearest(sub.xyz, cloud.xyz, workers=cfg.workers)]
    return labels, {"passes": steps, "subsampled_points": int(len(sub.xyz)), "points": int(len(cloud))}


def _prepare_threads(cfg: SamplingConfig, device: torch.device) -> int:
    """Threads that prepare patches (their k-d trees) while a GPU runs the network: the job's
    ``cfg.workers``, at least one (the main thread only waits for the GPU). None on the CPU: the
    network's OpenMP threads already hold the job's cores and a thread beside them stalls their
    barriers (measured on 2 cores, issue 23: 1 or 2 threads ahead gained nothing)."""
    if device.type != "cuda":
        return 0
    return max((os.cpu_count() or 1) if cfg.workers == -1 else cfg.workers, 1)


def render_sample(cloud: Cloud, predictions: np.ndarray, max_points: int = 200_000, seed: int = 0) -> dict[str, np.ndarray]:
    """A random subsample of the test points for the qualitative figures (xyz, truth, pred)."""
    n = len(cloud)
    keep = np.sort(np.random.default_rng(seed).choice(n, max_points, replace=False)) if n > max_points else np.arange(n)
    return {"xyz": cloud.xyz[keep], "truth": cloud.labels[keep], "pred": predictions[keep].astype(np.int64),
            "class_names": np.asarray(cloud.class_names)}


def write_render(path: str | Path, cloud: Cloud, predictions: np.ndarray) -> None:
    """The figures' render sample of a scored cloud, written atomically (npz, no pickles)."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **render_sample(cloud, predictions))


class PassProgress:
    """The test pass's progress (``predict_split``'s ``progress``): a tqdm bar on a terminal
    (passes, and the least possibility against the threshold), an INFO log line every 10 s."""

    def __init__(self, threshold: float):
        self.threshold, self.bar, self.last = threshold, None, time.perf_counter()

    def __enter__(self):
        from tqdm import tqdm

        self.bar = tqdm(desc="test pass", unit=" passes", mininterval=2, disable=None, file=sys.stderr)
        return self

    def __exit__(self, *exc) -> None:
        self.bar.close()

    def __call__(self, step: int, minimum: float) -> None:
        self.bar.update(1)
        self.bar.set_postfix_str(f"least possibility {minimum:.3f} of {self.threshold}", refresh=False)
        if time.perf_counter() - self.last > 10:
            log.info("test pass %d: least possibility %.3f", step, minimum)
            self.last = time.perf_counter()
