"""The Chapter 4 point-network jobs: one RandLA-Net trained per (dataset, subset), scored on points.

Each job reads files and writes files (atomically); the workflow's scripts only pass paths and
parameters.

- ``train_randlanet``: a subset's training split(s) (``pcss.points.data.read_split``), less a
  validation region (``pcss.points.validation``) unless a validation split is named -> grid
  sub-sampling -> ``TrainingSamples`` (and ``ValidationSamples``, which pick the best epoch by
  mIoU) -> ``pcss.train.publish.train_model`` (Adam, exponential decay, weighted cross-entropy)
  -> weights (safetensors) with a JSON sidecar holding everything prediction needs
  (architecture, sampling, the subset's feature columns and neighbourhood, class names) and
  what validated, and the training history beside them.
- ``evaluate_randlanet``: the model and the subset's test split -> the test pass over the whole
  cloud (``predict_split``: every original point labelled) -> one confusion matrix over every
  labelled test point -> the metrics document, and a render sample for the figures.

Class weights: ``pcss.train.class_weights`` over the labels of the grid-subsampled training
points (what the loss sees); Open3D-ML's RandLA-Net uses w = 1 / (f + 0.02), which is
``inverse_frequency`` with ``class_weight_eps`` 0.02, the points section's default.
"""

from __future__ import annotations

import logging
import time
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import torch
from torch.utils.data import ConcatDataset

from pcss.errors import ConfigError
from pcss.points.data import (Cloud, FeatureScaling, PassProgress, SamplingConfig, TrainingSamples, predict_split,
                              read_split, subsample, write_render)
from pcss.points.randlanet import RandLANet
from pcss.points.validation import ValidationSamples, validation_region
from pcss.results.metrics import confusion_matrix, metrics_json
from pcss.results.run import run_keys
from pcss.train import WeightedCrossEntropy, class_weights, derive_seed
from pcss.train.publish import load_model, train_model, training_config
from pcss.train.sidecars import agree, check_neighbourhood

log = logging.getLogger(__name__)
SIDECAR_KIND = "point network"
SIDECAR_SCHEMA = "point_model"
NETWORK_LABELS = {"randlanet": "RandLA-Net"}
# Points per network call of the test pass (num_points x inference_batch): about 2 KB each.
MAX_POINTS_PER_CALL = 2**23


def build_point_network(architecture: Mapping[str, Any]) -> RandLANet:
    arch = dict(architecture)
    name = arch.pop("network")
    if name != "randlanet":
        raise ValueError(f"unknown point network {name!r}; known: randlanet")
    return RandLANet(arch.pop("in_channels"), arch.pop("n_classes"), dims=tuple(arch.pop("dims")), **arch)


def train_randlanet(train_dirs: Sequence[str | Path], model_path: str | Path, settings: Mapping[str, Any], *,
                    checkpoints: str | Path, val_dir: str | Path | None = None, threads: int | None = None,
                    dataset: str = "", progress: bool = True) -> dict[str, Any]:
    """Train on the subset tables under ``train_dirs`` (see ``PointsPlan.train_params``), the best
    epoch picked on ``val_dir``'s split or else on a region of the training split."""
    clouds = [read_split(d) for d in train_dirs]
    _same_columns(clouds)
    clouds, val_cloud, validation = _validation(clouds, val_dir, settings)
    _same_columns([clouds[0], val_cloud])
    scaling = FeatureScaling.fit(clouds)
    clouds, val_cloud = [scaling.apply(c) for c in clouds], scaling.apply(val_cloud)
    cfg = replace(SamplingConfig.from_dict(settings["sampling"]), workers=threads or 1)
    subs = [subsample(c, cfg) for c in clouds]
    n_classes = len(clouds[0].class_names)
    counts = np.sum([np.bincount(s.labels[s.labels >= 0], minlength=n_classes)[:n_classes] for s in subs], axis=0)
    weights = class_weights(counts, settings["class_weights"], eps=settings["class_weight_eps"])
    train_cfg = training_config(settings["training"], threads)
    items = train_cfg.steps_per_epoch * train_cfg.batch_size if train_cfg.steps_per_epoch else len(subs)
    shares = items_per_cloud(items, [len(s.xyz) for s in subs])
    seed = int(settings["seed"])
    data = ConcatDataset([TrainingSamples(s, n, cfg, seed=seed + i) for i, (s, n) in enumerate(zip(subs, shares)) if n])
    val_data = ValidationSamples(subsample(val_cloud, cfg), cfg, seed=derive_seed(seed, "validation"))
    validation["patches"] = len(val_data)
    architecture = {"network": "randlanet", "in_channels": 3 + len(clouds[0].columns), "n_classes": n_classes,
                    **settings["network_options"]}
    sidecar = {
        "kind": SIDECAR_KIND, "dataset": dataset, "subset": settings["subset"],
        "subset_label": settings.get("subset_label", settings["subset"]),
        "columns": clouds[0].columns, "neighbourhood": settings.get("neighbourhood"),
        "sampling": cfg.to_dict(), "feature_scaling": scaling.to_dict(), "class_names": clouds[0].class_names,
        "ignore_index": -1, "offset": clouds[0].offset,
        "class_weights": {"formula": settings["class_weights"], "eps": settings["class_weight_eps"],
                          "weights": weights.tolist(), "point_counts": counts.astype(int).tolist()},
        "train_points": int(sum(len(c) for c in clouds)), "train_points_subsampled": int(sum(len(s.xyz) for s in subs)),
    }
    return train_model(build_point_network, architecture, data, val_data,
                       loss=WeightedCrossEntropy(torch.as_tensor(weights)), config=train_cfg, seed=seed,
                       n_classes=n_classes, checkpoints=checkpoints, model_path=model_path, sidecar=sidecar,
                       validation=validation, describe=f"{dataset} {settings['subset']} randlanet",
                       progress=progress)


def _validation(clouds: list[Cloud], val_dir, settings) -> tuple[list[Cloud], Cloud, dict[str, Any]]:
    """(training clouds, validation cloud, the sidecar's record): the named split, else a region
    of the largest training cloud (pcss.points.validation)."""
    if val_dir is not None:
        val = read_split(val_dir)
        return clouds, val, {"mode": "split", "source": str(val_dir), "val_points": len(val)}
    largest = int(np.argmax([len(c) for c in clouds]))
    train, val, record = validation_region(clouds[largest], settings["val_fraction"], settings["val_buffer"],
                                           where="points val_fraction / val_buffer")
    return [*clouds[:largest], train, *clouds[largest + 1:]], val, record


def _same_columns(clouds: Sequence[Cloud]) -> None:
    first = clouds[0]
    for c in clouds[1:]:
        if c.columns != first.columns or c.class_names != first.class_names:
            raise ValueError(f"{c.source}: columns / classes {c.columns} {c.class_names} differ from "
                             f"{first.source}'s {first.columns} {first.class_names}")


def items_per_cloud(items: int, sizes: Sequence[int]) -> list[int]:
    """Items per epoch spread over the clouds (or graphs) by their size (largest remainders), each >= 0."""
    raw = np.asarray(sizes, float) / max(sum(sizes), 1) * items
    out = np.floor(raw).astype(int)
    for i in np.argsort(out - raw)[: items - out.sum()]:
        out[i] += 1
    return out.tolist()


def load_point_model(path: str | Path, device="cpu") -> tuple[RandLANet, dict[str, Any]]:
    """A trained point network and its sidecar; loading executes nothing (safetensors + JSON),
    and allocates nothing before the sidecar is checked (``point_model`` schema,
    ``check_point_sidecar``) and the weights' shapes fit its architecture."""
    return load_model(path, SIDECAR_KIND, build_point_network, device, schema=SIDECAR_SCHEMA,
                      check=check_point_sidecar)


def check_point_sidecar(sidecar: Mapping[str, Any]) -> None:
    """ValueError naming the keys where a schema-valid sidecar disagrees with itself."""
    arch, sampling = sidecar["architecture"], sidecar["sampling"]
    agree("architecture/in_channels", arch["in_channels"], "3 + the number of columns", 3 + len(sidecar["columns"]))
    agree("architecture/n_classes", arch["n_classes"], "the number of class_names", len(sidecar["class_names"]))
    agree("feature_scaling/columns", sidecar["feature_scaling"]["columns"], "columns", sidecar["columns"])
    for key in ("mean", "std"):
        agree(f"feature_scaling/{key} (its length)", len(sidecar["feature_scaling"][key]),
              "the number of columns", len(sidecar["columns"]))
    agree("sampling/ratios (one per layer)", len(sampling["ratios"]), "architecture/dims (the layers)",
          len(arch["dims"]))
    if "imported" in sidecar:
        agree("imported/label_ids (one per class)", len(sidecar["imported"]["label_ids"]),
              "the number of class_names", len(sidecar["class_names"]))
    cfg = SamplingConfig.from_dict(sampling)
    if cfg.min_points() > cfg.num_points:
        raise ValueError(f"sampling/num_points {cfg.num_points}: a patch's last layer would hold fewer than "
                         f"k = {cfg.k} points after the ratios {list(cfg.ratios)} (it needs {cfg.min_points()})")
    if cfg.num_points * cfg.inference_batch > MAX_POINTS_PER_CALL:
        raise ValueError(f"sampling/num_points {cfg.num_points} x sampling/inference_batch {cfg.inference_batch} "
                         f"is more than the {MAX_POINTS_PER_CALL:,} points a network call may take")
    if sidecar["neighbourhood"] is not None:
        check_neighbourhood(sidecar["neighbourhood"], "neighbourhood")


def evaluate_randlanet(model_path: str | Path, test_dir: str | Path, metrics_path: str | Path,
                       render_path: str | Path, *, split: str, dataset: str, seed: int = 0,
                       device: str = "auto", threads: int | None = None, progress: bool = True) -> dict[str, Any]:
    """The metrics document of one model on one test split (every labelled point counted)."""
    from pcss.train import pick_device

    if threads:
        torch.set_num_threads(threads)
    model, sidecar = load_point_model(model_path)
    cloud = read_split(test_dir)
    if cloud.columns != sidecar["columns"]:
        raise ConfigError(f"{test_dir}: columns {cloud.columns} are not the model's {sidecar['columns']} "
                          f"({model_path})")
    scaled = FeatureScaling.from_dict(sidecar["feature_scaling"]).apply(cloud)
    cfg = replace(SamplingConfig.from_dict(sidecar["sampling"]), workers=threads or 1)
    start = time.perf_counter()
    with PassProgress(cfg.threshold) if progress else nullcontext(False) as report:
        pred, info = predict_split(model, scaled, cfg, device=pick_device(device), seed=seed, progress=report)
    seconds = time.perf_counter() - start
    names = sidecar["class_names"]
    cm = confusion_matrix(cloud.labels, pred, len(names))
    run = run_keys("points", sidecar["architecture"]["network"], sidecar["subset"], dataset, split,
                   method_label=NETWORK_LABELS.get(sidecar["architecture"]["network"]),
                   variant_label=sidecar["subset_label"], columns=sidecar["columns"],
                   neighbourhood=sidecar.get("neighbourhood"))
    doc = metrics_json(metrics_path, cm, names, train_seconds=sidecar["train_seconds"], test_seconds=seconds,
                       dropped={"unlabelled": int((cloud.labels < 0).sum())}, run=run,
                       config={"sidecar": {k: sidecar[k] for k in ("architecture", "sampling", "columns", "feature_scaling",
                                                                    "training", "class_weights", "validation")}},
                       extra={"test_pass": info})
    write_render(render_path, cloud, pred)
    return doc

