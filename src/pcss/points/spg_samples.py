"""Superpoint Graph's items for the one training loop (``pcss.train.fit``) and its test pass.

- ``SuperpointCloud``: a split's points (x, y, z and the subset's scaled channels), each one's
  superpoint, and the graph of the split's graph file (superedge features standardised).
- ``GraphSamples`` (training): item i of epoch e is a subsampled graph drawn from a generator
  seeded with (seed, e, i), as the reference draws one (``spg_data.subsample_graph``: 100
  neighbourhoods of 3 hops, at most 512 superpoints large enough to embed), its superpoints'
  points drawn and augmented (``spg_data.augment``); the target is each superpoint's majority
  class (-1, not counted, for a superpoint without labelled points). Batches of two graphs, as
  the reference trains (``collate_graphs``).
- ``WholeGraph`` (validation): the whole graph, every superpoint drawn with its id's seed, and
  the index that gives each labelled point its superpoint's logits: the validation mIoU is then
  the point-wise mIoU of the region, not a count of superpoints.
- ``superpoint_logits`` (test pass): the whole graph's logits averaged over ``test_samples``
  seeded draws (the reference averages 10).
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Mapping

import numpy as np
import torch
from torch.utils.data import Dataset

from pcss.points.spg_data import Members, augment, sample_superpoints, subsample_graph
from pcss.train import derive_seed


@dataclass(frozen=True)
class SpgSampling:
    """How superpoints and graphs are drawn (the reference's defaults)."""
    points: int = 128                # points drawn per superpoint
    min_points: int = 40             # fewer: a zero embedding
    neighbourhoods: int = 100        # training graph: the union of this many random neighbourhoods
    order: int = 3                   # of this many hops
    max_superpoints: int = 512       # then cut at this many superpoints of >= min_points points
    rotate: bool = True              # turn each drawn superpoint about z (training)
    jitter: float = 0.01             # N(0, jitter) on every channel (training) ...
    jitter_clip: float = 0.05        # ... clipped here
    test_samples: int = 10           # draws averaged by the test pass

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> "SpgSampling":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(doc) - known)
        if unknown:
            raise TypeError(f"unknown Superpoint Graph sampling key(s) {unknown}; known: {sorted(known)}")
        return cls(**dict(doc))


@dataclass
class SuperpointCloud:
    """Per point ``xyz`` (N, 3), ``channels`` (N, F) float32, ``labels`` (N,) and ``superpoint``
    (N,); per superpoint ``size`` and ``histogram``; superedges ``source -> target`` with their
    standardised ``edge_features`` (E, 13) float32."""
    xyz: np.ndarray
    channels: np.ndarray
    labels: np.ndarray
    superpoint: np.ndarray
    size: np.ndarray
    histogram: np.ndarray
    source: np.ndarray
    target: np.ndarray
    edge_features: np.ndarray
    members: Members = None

    def __post_init__(self) -> None:
        if self.members is None:
            self.members = Members.of(self.superpoint, len(self.size))

    @property
    def n_superpoints(self) -> int:
        return len(self.size)

    @property
    def majority(self) -> np.ndarray:
        """Each superpoint's most frequent class; -1 where none of its points is labelled."""
        counted = self.histogram.sum(axis=1) > 0
        return np.where(counted, self.histogram.argmax(axis=1), -1).astype(np.int64)

    def part(self, keep: np.ndarray) -> "SuperpointCloud":
        """The graph induced on the superpoints ``keep`` (bool per superpoint), with their points."""
        keep = np.asarray(keep, bool)
        new_id = np.full(len(keep), -1, np.int64)
        new_id[keep] = np.arange(int(keep.sum()))
        points = keep[self.superpoint]
        edges = keep[self.source] & keep[self.target]
        return replace(self, xyz=self.xyz[points], channels=self.channels[points], labels=self.labels[points],
                       superpoint=new_id[self.superpoint[points]], size=self.size[keep],
                       histogram=self.histogram[keep], source=new_id[self.source[edges]],
                       target=new_id[self.target[edges]], edge_features=self.edge_features[edges], members=None)


def graph_inputs(cloud: SuperpointCloud, ids: np.ndarray, edges: np.ndarray, sampling: SpgSampling, *,
                 rng: np.random.Generator | None = None, seed: int = 0) -> tuple[torch.Tensor, ...]:
    """The network's inputs for the superpoints ``ids`` and the superedges ``edges`` among them
    (``SuperpointGraphNet.forward``'s order): drawn with ``rng`` and augmented (training), or
    each superpoint with its id's seed (validation and test)."""
    local = np.full(cloud.n_superpoints, -1, np.int64)
    local[ids] = np.arange(len(ids))
    points, diameters, counts = sample_superpoints(cloud.xyz, cloud.channels, cloud.members, ids,
                                                   sampling.points, sampling.min_points, rng=rng, seed=seed)
    if rng is not None:
        augment(points, counts, rng, rotate=sampling.rotate, jitter=sampling.jitter, clip=sampling.jitter_clip,
                min_points=sampling.min_points)
    return (torch.from_numpy(points), torch.from_numpy(diameters), torch.from_numpy(counts),
            torch.from_numpy(local[cloud.source[edges]]), torch.from_numpy(local[cloud.target[edges]]),
            torch.from_numpy(np.ascontiguousarray(cloud.edge_features[edges], np.float32)))


class GraphSamples(Dataset):
    """``items`` training graphs per epoch drawn from one cloud (module docstring)."""

    def __init__(self, cloud: SuperpointCloud, items: int, sampling: SpgSampling, seed: int = 0):
        self.cloud, self.items, self.sampling, self.seed = cloud, int(items), sampling, int(seed)
        self.epoch = 1
        self.majority = cloud.majority

    def __len__(self) -> int:
        return self.items

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __getitem__(self, index: int) -> dict[str, Any]:
        s = self.sampling
        rng = np.random.default_rng(derive_seed(self.seed, "spg", self.epoch, index))
        ids, edges = subsample_graph(self.cloud.size, self.cloud.source, self.cloud.target, rng,
                                     neighbourhoods=s.neighbourhoods, order=s.order, max_big=s.max_superpoints,
                                     min_points=s.min_points)
        return {"inputs": graph_inputs(self.cloud, ids, edges, s, rng=rng),
                "target": torch.from_numpy(self.majority[ids])}


class WholeGraph(Dataset):
    """The whole graph of a validation cloud, with each labelled point's superpoint (one item)."""

    def __init__(self, cloud: SuperpointCloud, sampling: SpgSampling, seed: int = 0):
        self.cloud, self.sampling, self.seed = cloud, sampling, int(seed)
        self.labelled = np.flatnonzero(cloud.labels >= 0)

    def __len__(self) -> int:
        return 1

    def __getitem__(self, index: int) -> dict[str, Any]:
        c = self.cloud
        inputs = graph_inputs(c, np.arange(c.n_superpoints), np.arange(len(c.source)), self.sampling,
                              seed=derive_seed(self.seed, "draw", index))
        return {"inputs": (*inputs, torch.from_numpy(c.superpoint[self.labelled])),
                "target": torch.from_numpy(c.labels[self.labelled])}


def collate_graphs(items: list[dict[str, Any]]) -> dict[str, Any]:
    """Items' graphs as one graph of disjoint parts: superpoints stacked, superedge ends and
    point-to-superpoint indices (validation) shifted past the earlier items' superpoints."""
    shift, parts = 0, []
    for item in items:
        points, diameter, counts, source, target, features, *expand = item["inputs"]
        parts.append((points, diameter, counts, source + shift, target + shift, features,
                      *(e + shift for e in expand)))
        shift += len(points)
    inputs = tuple(torch.cat(column) for column in zip(*parts))
    return {"inputs": inputs, "target": torch.cat([item["target"] for item in items])}


def superpoint_logits(model: torch.nn.Module, cloud: SuperpointCloud, sampling: SpgSampling, *, seed: int = 0,
                      device: torch.device | str = "cpu", autocast=None) -> np.ndarray:
    """(S, classes) float32: the whole graph's logits averaged over ``sampling.test_samples``
    draws, each superpoint's draw d seeded by (seed, d) and its id."""
    model.eval()
    total = None
    every, all_edges = np.arange(cloud.n_superpoints), np.arange(len(cloud.source))
    with torch.inference_mode():
        for draw in range(sampling.test_samples):
            inputs = graph_inputs(cloud, every, all_edges, sampling, seed=derive_seed(seed, "draw", draw))
            inputs = tuple(t.to(device) for t in inputs)
            with autocast() if autocast is not None else nullcontext():
                logits = model(*inputs).float().cpu()
            total = logits if total is None else total + logits
    return (total / sampling.test_samples).numpy()
