"""Superpoint Graph's training and validation items (``pcss.points.spg_samples``)."""

from __future__ import annotations

import numpy as np
import torch

from pcss.points.spg import SpgConfig, SuperpointGraphNet
from pcss.points.spg_samples import (GraphSamples, SpgSampling, SuperpointCloud, WholeGraph, collate_graphs,
                                     superpoint_logits)

SAMPLING = SpgSampling(points=16, min_points=5, neighbourhoods=3, order=1, max_superpoints=6, test_samples=2)


def chain_cloud(n_sp: int = 12, per: int = 20, seed: int = 0) -> SuperpointCloud:
    """Superpoints along x, each linked to the next (both ways); labels by thirds, some unlabelled."""
    rng = np.random.default_rng(seed)
    sizes = np.full(n_sp, per)
    sizes[3] = 3                                            # too small to embed
    superpoint = np.repeat(np.arange(n_sp), sizes)
    xyz = np.column_stack([superpoint + rng.uniform(0, 0.9, len(superpoint)), rng.uniform(0, 1, (len(superpoint), 2))])
    labels = (superpoint * 3 // n_sp).astype(np.int64)
    labels[superpoint == 5] = -1                            # a superpoint with no labelled point
    histogram = np.zeros((n_sp, 3), np.int64)
    np.add.at(histogram, (superpoint[labels >= 0], labels[labels >= 0]), 1)
    source = np.concatenate([np.arange(n_sp - 1), np.arange(1, n_sp)])
    target = np.concatenate([np.arange(1, n_sp), np.arange(n_sp - 1)])
    return SuperpointCloud(xyz=xyz, channels=rng.normal(size=(len(xyz), 2)).astype(np.float32), labels=labels,
                           superpoint=superpoint, size=sizes, histogram=histogram, source=source, target=target,
                           edge_features=rng.normal(size=(len(source), 13)).astype(np.float32))


def test_the_majority_class_ignores_superpoints_without_labels():
    cloud = chain_cloud()
    assert cloud.majority[5] == -1 and cloud.majority[0] == 0 and cloud.majority[11] == 2


def test_a_part_is_the_induced_graph_with_its_points():
    cloud = chain_cloud()
    keep = np.zeros(cloud.n_superpoints, bool)
    keep[[2, 3, 4, 9]] = True
    part = cloud.part(keep)
    assert part.n_superpoints == 4 and len(part.xyz) == int(cloud.size[keep].sum())
    assert sorted(zip(part.source.tolist(), part.target.tolist())) == [(0, 1), (1, 0), (1, 2), (2, 1)]
    np.testing.assert_array_equal(np.bincount(part.superpoint), part.size)
    np.testing.assert_array_equal(part.xyz[part.superpoint == 3], cloud.xyz[cloud.superpoint == 9])


def test_training_items_depend_on_the_epoch_and_index_only():
    data = GraphSamples(chain_cloud(), items=4, sampling=SAMPLING, seed=1)
    data.set_epoch(2)
    a, b = data[1], data[1]
    assert all(torch.equal(x, y) for x, y in zip(a["inputs"], b["inputs"]))
    data.set_epoch(3)
    other = data[1]["inputs"][0]
    assert other.shape != a["inputs"][0].shape or not torch.equal(other, a["inputs"][0])
    points, diameter, counts, source, target, features = a["inputs"]
    assert (counts >= SAMPLING.min_points).sum() <= SAMPLING.max_superpoints
    assert int(source.max()) < len(points) and len(features) == len(source)


def test_two_graphs_collate_into_one_of_disjoint_parts_and_the_net_takes_them():
    cloud = chain_cloud()
    data = GraphSamples(cloud, items=2, sampling=SAMPLING, seed=2)
    batch = collate_graphs([data[0], data[1]])
    points, diameter, counts, source, target, features = batch["inputs"]
    first = len(data[0]["inputs"][0])
    assert len(points) == first + len(data[1]["inputs"][0]) == len(batch["target"])
    later = source >= first
    assert torch.all((target >= first) == later)             # no superedge between the two graphs
    net = SuperpointGraphNet(SpgConfig(classes=3, in_features=5, stn_features=5, points=16, min_points=5,
                                       iterations=2))
    assert net(*batch["inputs"]).shape == (len(points), 3)


def test_the_validation_item_scores_every_labelled_point_through_its_superpoint():
    cloud = chain_cloud()
    item = collate_graphs([WholeGraph(cloud, SAMPLING, seed=0)[0]])
    *inputs, expand = item["inputs"]
    assert len(expand) == len(item["target"]) == int((cloud.labels >= 0).sum())
    torch.manual_seed(0)
    net = SuperpointGraphNet(SpgConfig(classes=3, in_features=5, stn_features=5, points=16, min_points=5,
                                       iterations=2)).eval()
    with torch.inference_mode():
        per_superpoint = net(*inputs)
        per_point = net(*inputs, expand)
    torch.testing.assert_close(per_point, per_superpoint[expand])
    # the test pass: the same draws averaged, repeatable
    once = superpoint_logits(net, cloud, SAMPLING, seed=4)
    np.testing.assert_array_equal(once, superpoint_logits(net, cloud, SAMPLING, seed=4))
    assert once.shape == (cloud.n_superpoints, 3)


def test_the_embedding_in_eval_is_the_same_in_chunks(monkeypatch):
    import pcss.points.spg as spg

    cloud = chain_cloud(n_sp=30)
    item = WholeGraph(cloud, SAMPLING, seed=0)[0]
    torch.manual_seed(0)
    net = SuperpointGraphNet(SpgConfig(classes=3, in_features=5, stn_features=5, points=16, min_points=5,
                                       iterations=2)).eval()
    with torch.inference_mode():
        whole = net(*item["inputs"][:-1])
        monkeypatch.setattr(spg, "EVAL_CHUNK", 7)
        chunked = net(*item["inputs"][:-1])
    torch.testing.assert_close(whole, chunked)
