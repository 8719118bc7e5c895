"""The Chapter 4 Superpoint Graph jobs: a split's graph, one model per (dataset, subset), its scores.

- ``build_graph``: a split's tiles and their superpoint tables (the ``partition`` jobs') -> the
  split's graph file (``pcss.points.spg_graph``, ``spg_data.write_graph``). One partition per
  split serves every subset, so that subsets compare networks, not partitions.
- ``train_spg``: the subset's training split(s) with their graphs, less a validation region
  (``pcss.datasets.regions.far_end_block``, the region RandLA-Net validates on; a superpoint
  validates when all its points lie in the region, trains when all lie before the buffer) unless
  a validation split is named -> ``GraphSamples`` / ``WholeGraph`` -> ``pcss.train.publish.
  train_model`` (Adam 0.01, ×0.7 at the reference's lr steps, element-wise gradient clipping at
  1, unweighted cross-entropy on each superpoint's majority class, the best epoch by the
  region's point-wise mIoU) -> weights (safetensors) and a JSON sidecar holding what prediction
  needs: the partition's settings, the adjacency, the subset's columns and their scaling, the
  edge features' training statistics.
- ``evaluate_spg``: the model, the test split's graph and subset -> the logits of every
  superpoint averaged over the reference's 10 draws -> each point takes its superpoint's class
  -> one confusion matrix over every labelled test point -> the metrics document, with the
  partition's oracle OA (each point labelled with its superpoint's majority class: what a
  perfect classifier of superpoints would score) and a render sample.

Point channels, as the reference feeds them: x, y, z of each superpoint centred and divided by
its diameter; colours as rgb / 255 - 0.5; every other column (geometric features, intensity)
standardised with the training split's mean and deviation.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import torch
from torch.utils.data import ConcatDataset

from pcss.datasets.regions import far_end_block
from pcss.errors import CloudFormatError, ConfigError
from pcss.io.tiles import tile_paths
from pcss.points.data import Cloud, FeatureScaling, read_split, split_tiles, write_render
from pcss.points.jobs import items_per_cloud
from pcss.points.partition import PartitionConfig, partition_cloud
from pcss.points.spg import SpgConfig, SuperpointGraphNet
from pcss.points.spg_data import edge_statistics, read_graph, standardise, write_graph
from pcss.points.spg_graph import cloud_graph, split_graph
from pcss.points.spg_samples import (GraphSamples, SpgSampling, SuperpointCloud, WholeGraph, collate_graphs,
                                     superpoint_logits)
from pcss.results.metrics import confusion_matrix, metrics_json
from pcss.results.run import run_keys
from pcss.train import WeightedCrossEntropy, class_weights, derive_seed, pick_device
from pcss.train.device import Placement
from pcss.train.publish import load_model, train_model, training_config
from pcss.train.sidecars import agree, check_neighbourhood

log = logging.getLogger(__name__)
SIDECAR_KIND = "superpoint graph"
SIDECAR_SCHEMA = "spg_model"
NETWORK_LABEL = "SPG"
COLOURS = ("r", "g", "b", "red", "green", "blue")
_ARCH_KEYS = {"in_features": "in_features", "n_classes": "classes", "points": "points",
              "min_points": "min_points", "iterations": "iterations"}


def build_spg(architecture: Mapping[str, Any]) -> SuperpointGraphNet:
    """The network of an architecture record ({"network": "spg", in_features, n_classes, ...})."""
    arch = dict(architecture)
    if arch.pop("network", None) != "spg":
        raise ValueError(f"not a Superpoint Graph architecture: {dict(architecture)}")
    unknown = sorted(set(arch) - set(_ARCH_KEYS))
    if unknown:
        raise ValueError(f"unknown Superpoint Graph architecture key(s) {unknown}")
    options = {_ARCH_KEYS[k]: v for k, v in arch.items()}
    options["stn_features"] = options["in_features"]
    return SuperpointGraphNet(SpgConfig(**options))


# --------------------------------------------------------------------------- the graph

def build_graph(tiles_dir: str | Path, superpoint_dirs: Sequence[str | Path], out: str | Path, *,
                adjacency: str, voxel: float, k: int = 10) -> dict[str, Any]:
    """A split's graph file from its tiles (manifest order) and the partition's part folders."""
    tiles = tile_paths(tiles_dir)
    tables = {p.stem: p for d in superpoint_dirs for p in Path(d).glob("*.parquet")}
    missing = [t.name for t in tiles if t.stem not in tables]
    if missing:
        raise CloudFormatError(tiles_dir, f"no superpoint table for tile(s) {missing[:5]} in "
                                          f"{[str(d) for d in superpoint_dirs][:3]}")
    arrays = split_graph(tiles, [tables[t.stem] for t in tiles], adjacency=adjacency, voxel=voxel, k=k)
    write_graph(out, arrays)
    return {"points": len(arrays["superpoint"]), "superpoints": len(arrays["size"]),
            "superedges": len(arrays["source"])}


def read_graph_cloud(graph_path: str | Path, subset_dir: str | Path) -> tuple[dict[str, np.ndarray], Cloud]:
    """A split's graph and a subset's cloud of the same split, checked to be row-aligned."""
    graph = read_graph(graph_path)
    cloud = read_split(subset_dir)
    tiles = split_tiles(subset_dir)
    if tiles != graph["tiles"].tolist() or len(cloud) != len(graph["superpoint"]):
        raise CloudFormatError(graph_path, f"the graph's {len(graph['tiles'])} tiles ({len(graph['superpoint'])} "
                                           f"points) are not those of the subset {subset_dir} ({len(tiles)} tiles, "
                                           f"{len(cloud)} points): rebuild the graph of this split")
    if list(graph["class_names"]) != list(cloud.class_names):
        raise CloudFormatError(graph_path, f"class names {list(graph['class_names'])} differ from the "
                                           f"subset's {cloud.class_names}")
    return graph, cloud


def channel_scaling(clouds: Sequence[Cloud]) -> FeatureScaling:
    """Colours to rgb / 255 - 0.5 (the reference's), every other column standardised (module docstring)."""
    return FeatureScaling.fit(clouds, as_stored=(), fixed={c: (127.5, 255.0) for c in COLOURS})


def superpoint_cloud(graph: Mapping[str, np.ndarray], cloud: Cloud, edge_mean: np.ndarray,
                     edge_std: np.ndarray) -> SuperpointCloud:
    """The network's view of a cloud whose channels are already scaled, and of its graph."""
    return SuperpointCloud(
        xyz=cloud.xyz.astype(np.float64), channels=cloud.features, labels=cloud.labels,
        superpoint=graph["superpoint"].astype(np.int64), size=graph["size"].astype(np.int64),
        histogram=graph["histogram"].astype(np.int64), source=graph["source"].astype(np.int64),
        target=graph["target"].astype(np.int64),
        edge_features=standardise(graph["edge_features"], edge_mean, edge_std).astype(np.float32))


# --------------------------------------------------------------------------- training

def train_spg(train_graphs: Sequence[str | Path], train_dirs: Sequence[str | Path], model_path: str | Path,
              settings: Mapping[str, Any], *, checkpoints: str | Path, val_graph: str | Path | None = None,
              val_dir: str | Path | None = None, threads: int | None = None, dataset: str = "",
              progress: bool = True) -> dict[str, Any]:
    """Train on the subset tables under ``train_dirs`` with their splits' graphs (the module
    docstring); the best epoch on ``val_dir``'s split or else on a region of the training split."""
    pairs = [read_graph_cloud(g, d) for g, d in zip(train_graphs, train_dirs, strict=True)]
    clouds = [c for _, c in pairs]
    scaling = channel_scaling(clouds)
    edge_mean, edge_std = edge_statistics(np.concatenate([g["edge_features"] for g, _ in pairs]))
    graphs = [superpoint_cloud(g, scaling.apply(c), edge_mean, edge_std) for g, c in pairs]
    graphs, val, validation = _validation(graphs, clouds, val_graph, val_dir, settings, scaling, edge_mean, edge_std)
    sampling = SpgSampling.from_dict(settings["sampling"])
    names = clouds[0].class_names
    counts = np.sum([np.bincount(g.majority[g.majority >= 0], minlength=len(names))[:len(names)]
                     for g in graphs], axis=0)       # the loss counts superpoints, not points
    weights = class_weights(counts, settings["class_weights"], eps=settings["class_weight_eps"])
    cfg = training_config(settings["training"], threads)
    items = cfg.steps_per_epoch * cfg.batch_size if cfg.steps_per_epoch else len(graphs)
    shares = items_per_cloud(items, [g.n_superpoints for g in graphs])
    seed = int(settings["seed"])
    data = ConcatDataset([GraphSamples(g, n, sampling, seed=derive_seed(seed, i)) for i, (g, n)
                          in enumerate(zip(graphs, shares)) if n])
    val_data = WholeGraph(val, sampling, seed=derive_seed(seed, "validation"))
    architecture = {"network": "spg", "in_features": 3 + len(clouds[0].columns), "n_classes": len(names),
                    "points": sampling.points, "min_points": sampling.min_points,
                    **dict(settings["network_options"])}
    sidecar = {
        "kind": SIDECAR_KIND, "dataset": dataset, "subset": settings["subset"],
        "subset_label": settings.get("subset_label", settings["subset"]), "columns": clouds[0].columns,
        "neighbourhood": settings.get("neighbourhood"),
        "partition": PartitionConfig.from_dict(settings["partition"]).to_dict(),
        "adjacency": settings["adjacency"], "sampling": sampling.to_dict(), "feature_scaling": scaling.to_dict(),
        "edge_scaling": {"mean": edge_mean.tolist(), "std": edge_std.tolist()}, "class_names": names,
        "ignore_index": -1, "offset": clouds[0].offset,
        "class_weights": {"formula": settings["class_weights"], "eps": settings["class_weight_eps"],
                          "weights": weights.tolist(), "superpoint_counts": counts.astype(int).tolist()},
        "train_points": int(sum(len(g.labels) for g in graphs)),
        "train_superpoints": int(sum(g.n_superpoints for g in graphs)),
    }
    return train_model(build_spg, architecture, data, val_data, loss=WeightedCrossEntropy(torch.as_tensor(weights)),
                       config=cfg, seed=seed, n_classes=len(names), checkpoints=checkpoints, model_path=model_path,
                       sidecar=sidecar, validation=validation, collate_fn=collate_graphs,
                       describe=f"{dataset} {settings['subset']} spg", progress=progress)


def _validation(graphs, clouds, val_graph, val_dir, settings, scaling, edge_mean, edge_std):
    """(training graphs, validation graph, the sidecar's record): the named split, else the
    far-end region of the largest training graph, split at superpoints (module docstring)."""
    if val_dir is not None:
        graph, cloud = read_graph_cloud(val_graph, val_dir)
        val = superpoint_cloud(graph, scaling.apply(cloud), edge_mean, edge_std)
        return graphs, val, {"mode": "split", "source": str(val_dir), "val_points": len(cloud)}
    largest = int(np.argmax([len(c) for c in clouds]))
    g, cloud = graphs[largest], clouds[largest]
    block = far_end_block(cloud.xyz[:, :2], settings["val_fraction"], settings["val_buffer"],
                          where=f"points val_fraction / val_buffer: {cloud.source}")
    inside = np.bincount(g.superpoint, weights=block.inside, minlength=g.n_superpoints)
    before = np.bincount(g.superpoint, weights=block.train, minlength=g.n_superpoints)
    val_sp, train_sp = inside == g.size, before == g.size
    if not val_sp.any() or not train_sp.any():
        raise ConfigError(f"points val_fraction / val_buffer: {cloud.source}: no superpoint lies wholly in the "
                          f"{'validation region' if not val_sp.any() else 'training part'}")
    val, train = g.part(val_sp), g.part(train_sp)
    record = {"mode": "region", "source": cloud.source, **block.record, "val_points": len(val.labels),
              "left_out_points": int(len(cloud) - len(val.labels) - len(train.labels)),
              "val_superpoints": val.n_superpoints}
    return [*graphs[:largest], train, *graphs[largest + 1:]], val, record


# --------------------------------------------------------------------------- models and scores

def load_spg_model(path: str | Path, device="cpu") -> tuple[SuperpointGraphNet, dict[str, Any]]:
    """A trained Superpoint Graph and its sidecar (checked as every torch model's is)."""
    return load_model(path, SIDECAR_KIND, build_spg, device, schema=SIDECAR_SCHEMA, check=check_spg_sidecar)


def check_spg_sidecar(sidecar: Mapping[str, Any]) -> None:
    """ValueError naming the keys where a schema-valid sidecar disagrees with itself."""
    arch = sidecar["architecture"]
    agree("architecture/in_features", arch["in_features"], "3 + the number of columns", 3 + len(sidecar["columns"]))
    agree("architecture/n_classes", arch["n_classes"], "the number of class_names", len(sidecar["class_names"]))
    agree("architecture/points", arch["points"], "sampling/points", sidecar["sampling"]["points"])
    agree("architecture/min_points", arch["min_points"], "sampling/min_points", sidecar["sampling"]["min_points"])
    agree("feature_scaling/columns", sidecar["feature_scaling"]["columns"], "columns", sidecar["columns"])
    for key in ("mean", "std"):
        agree(f"feature_scaling/{key} (its length)", len(sidecar["feature_scaling"][key]),
              "the number of columns", len(sidecar["columns"]))
    if sidecar["neighbourhood"] is not None:
        check_neighbourhood(sidecar["neighbourhood"], "neighbourhood")


def model_inputs(sidecar: Mapping[str, Any], graph: Mapping[str, np.ndarray], cloud: Cloud,
                 scaled: bool = False) -> SuperpointCloud:
    """A cloud and its graph scaled as the model's training was (``scaled``: the channels are already)."""
    if list(cloud.columns) != list(sidecar["columns"]):
        raise ConfigError(f"{cloud.source}: columns {cloud.columns} are not the model's {sidecar['columns']}")
    if not scaled:
        cloud = FeatureScaling.from_dict(sidecar["feature_scaling"]).apply(cloud)
    edges = sidecar["edge_scaling"]
    return superpoint_cloud(graph, cloud, np.asarray(edges["mean"]), np.asarray(edges["std"]))


def label_cloud(model, sidecar: Mapping[str, Any], cloud: Cloud, *, threads: int = 1, device: str = "cpu",
                progress=None) -> tuple[np.ndarray, dict[str, Any]]:
    """Each point of a user's cloud (channels scaled, ``pcss.points.apply.model_cloud``)
    labelled: partitioned with the model's settings, its graph built, the superpoints classified."""
    partition = partition_cloud(cloud.xyz, PartitionConfig.from_dict(sidecar["partition"]), threads=threads,
                                progress=progress)
    graph = cloud_graph(cloud.xyz, cloud.labels, partition.superpoint, sidecar["class_names"],
                        adjacency=sidecar["adjacency"], voxel=sidecar["partition"]["voxel"],
                        k=sidecar["partition"]["k_adjacency"])
    sp_cloud = model_inputs(sidecar, graph, cloud, scaled=True)
    labels = predict_points(model, sidecar, sp_cloud, device=device)
    return labels, {"points": len(labels), "superpoints": sp_cloud.n_superpoints,
                    "superedges": int(len(sp_cloud.source)), "draws": sidecar["sampling"]["test_samples"]}


def predict_points(model, sidecar: Mapping[str, Any], sp_cloud: SuperpointCloud, *, seed: int = 0,
                   device: str = "cpu") -> np.ndarray:
    """Each point's class: its superpoint's argmax of the logits averaged over the test draws."""
    place = Placement.for_device(pick_device(device), True)
    place.model(model)
    logits = superpoint_logits(model, sp_cloud, SpgSampling.from_dict(sidecar["sampling"]), seed=seed,
                               device=place.device, autocast=place.autocast)
    return logits.argmax(axis=1)[sp_cloud.superpoint].astype(np.int64)


def evaluate_spg(model_path: str | Path, graph_path: str | Path, test_dir: str | Path, metrics_path: str | Path,
                 render_path: str | Path, *, split: str, dataset: str, seed: int = 0, device: str = "auto",
                 threads: int | None = None) -> dict[str, Any]:
    """The metrics document of one model on one test split (every labelled point counted)."""
    if threads:
        torch.set_num_threads(threads)
    model, sidecar = load_spg_model(model_path)
    graph, cloud = read_graph_cloud(graph_path, test_dir)
    sp_cloud = model_inputs(sidecar, graph, cloud)
    start = time.perf_counter()
    pred = predict_points(model, sidecar, sp_cloud, seed=seed, device=device)
    seconds = time.perf_counter() - start
    names = sidecar["class_names"]
    cm = confusion_matrix(cloud.labels, pred, len(names))
    oracle = confusion_matrix(cloud.labels, np.maximum(sp_cloud.majority, 0)[sp_cloud.superpoint], len(names))
    labelled = cloud.labels >= 0
    run = run_keys("points", "spg", sidecar["subset"], dataset, split, method_label=NETWORK_LABEL,
                   variant_label=sidecar["subset_label"], columns=sidecar["columns"],
                   neighbourhood=sidecar.get("neighbourhood"))
    test_pass = {"superpoints": sp_cloud.n_superpoints, "superedges": int(len(sp_cloud.source)),
                 "draws": sidecar["sampling"]["test_samples"],
                 "oracle_oa": float(np.trace(oracle) / max(int(labelled.sum()), 1))}
    doc = metrics_json(metrics_path, cm, names, train_seconds=sidecar["train_seconds"], test_seconds=seconds,
                       dropped={"unlabelled": int((~labelled).sum())}, run=run,
                       config={"sidecar": {k: sidecar[k] for k in ("architecture", "partition", "adjacency", "sampling",
                                                                    "columns", "training", "class_weights",
                                                                    "validation")}},
                       extra={"test_pass": test_pass})
    write_render(render_path, cloud, pred)
    return doc
