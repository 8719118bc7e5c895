"""Superpoint Graph's graph file and inputs (``pcss.points.spg_data``)."""

from __future__ import annotations

import numpy as np
import pytest

from pcss.errors import CloudFormatError
from pcss.points.spg_data import (Members, augment, class_histograms, edge_statistics, read_graph,
                                  sample_superpoints, standardise, write_graph)
from pcss.points.superedges import superedges


def _graph(rng):
    xyz = np.concatenate([rng.uniform([x, 0, 0], [x + 1, 1, 1], size=(200, 3)) for x in (0.0, 1.0, 2.0)])
    sp = np.repeat([0, 1, 2], 200)
    labels = np.repeat([1, 1, 0], 200)
    labels[5] = -1
    edges = superedges(xyz, sp, adjacency="knn")
    arrays = {"superpoint": sp, "size": edges.size.astype(np.int64), "centroid": edges.centroid,
              "histogram": class_histograms(sp, labels, 3, 2), "source": edges.source,
              "target": edges.target, "edge_features": edges.features, "tiles": np.array(["0_0", "1_0"]),
              "tile_points": np.array([300, 300]), "class_names": np.array(["ground", "facade"])}
    return xyz, arrays


def test_a_graph_file_reads_back_as_written_without_pickles(tmp_path):
    _, arrays = _graph(np.random.default_rng(0))
    assert arrays["histogram"].tolist() == [[0, 199], [0, 200], [200, 0]]     # the ignored point left out
    path = write_graph(tmp_path / "train.npz", arrays)
    back = read_graph(path)
    for k, v in arrays.items():
        np.testing.assert_array_equal(back[k], v)


@pytest.mark.parametrize("spoil, words", [
    (lambda a: a.pop("edge_features"), "without its array 'edge_features'"),
    (lambda a: a.update(size=a["size"] + 1), "'size' does not count"),
    (lambda a: a.update(target=a["target"][:-1]), "disagree on the number of superedges"),
    (lambda a: a.update(source=a["source"] + 10), "'source' holds ids outside"),
    (lambda a: a.update(centroid=a["centroid"].astype(np.int64)), "'centroid' is int64"),
    (lambda a: a.update(tile_points=np.array([300, 299])), "'tile_points' do not count"),
    (lambda a: a.update(class_names=np.array(["ground"])), "2 columns for 1 class names"),
])
def test_a_bad_graph_is_neither_written_nor_read(tmp_path, spoil, words):
    _, arrays = _graph(np.random.default_rng(1))
    good = write_graph(tmp_path / "good.npz", arrays)
    spoil(arrays)
    with pytest.raises(CloudFormatError, match=words):
        write_graph(tmp_path / "bad.npz", arrays)
    assert not (tmp_path / "bad.npz").exists()
    np.savez(tmp_path / "planted.npz", **arrays)
    with pytest.raises(CloudFormatError, match=words) as caught:
        read_graph(tmp_path / "planted.npz")
    assert str(tmp_path / "planted.npz") in str(caught.value)
    assert read_graph(good)                               # nothing else touched


def test_an_object_array_is_refused_without_running_it(tmp_path):
    _, arrays = _graph(np.random.default_rng(2))
    arrays["superpoint"] = np.array([object()] * 3, dtype=object)
    np.savez(tmp_path / "pickled.npz", **arrays)
    with pytest.raises(CloudFormatError, match="not a readable superpoint graph"):
        read_graph(tmp_path / "pickled.npz")


def test_inputs_are_centred_scaled_and_repeatable_at_test_time():
    rng = np.random.default_rng(3)
    xyz = np.concatenate([rng.uniform(0, 4, size=(500, 3)), rng.uniform(10, 10.5, size=(60, 3)),
                          rng.uniform(20, 21, size=(10, 3))])
    sp = np.repeat([0, 1, 2], [500, 60, 10])
    rgb = rng.uniform(0, 1, size=(len(xyz), 3))
    inputs, diameters, counts = sample_superpoints(xyz, rgb, Members.of(sp), np.array([0, 1, 2]), points=128,
                                                   min_points=40)
    assert inputs.shape == (3, 6, 128) and counts.tolist() == [500, 60, 10]
    np.testing.assert_allclose(inputs[:2, :3].mean(axis=2), 0, atol=1e-6)
    assert np.all(np.abs(inputs[:2, :3]) <= 1.0) and 3.5 < diameters[0] <= 4.0 and diameters[1] <= 0.5
    assert np.all(inputs[2] == 0) and diameters[2] == 0                 # under min_points: zeros
    again, _, _ = sample_superpoints(xyz, rgb, Members.of(sp), np.array([1, 0]), points=128)
    np.testing.assert_array_equal(again[0], inputs[1])                   # seeded by the superpoint id
    drawn, _, _ = sample_superpoints(xyz, rgb, Members.of(sp), np.array([0]), rng=np.random.default_rng(9))
    assert not np.array_equal(drawn[0], inputs[0])


def test_augmentation_turns_each_superpoint_about_z_and_jitters_within_the_clip():
    rng = np.random.default_rng(5)
    xyz = rng.uniform(0, 1, size=(300, 3))
    sp = np.repeat([0, 1, 2], [150, 130, 20])
    inputs, _, counts = sample_superpoints(xyz, xyz[:, :1], Members.of(sp), np.arange(3))
    turned = augment(inputs.copy(), counts, np.random.default_rng(1), jitter=0.0)
    np.testing.assert_allclose(np.hypot(turned[:2, 0], turned[:2, 1]), np.hypot(inputs[:2, 0], inputs[:2, 1]),
                               atol=1e-6)                                  # a rotation about z
    np.testing.assert_array_equal(turned[:, 2:], inputs[:, 2:])           # z and the channels kept
    assert not np.allclose(turned[0, 0], inputs[0, 0])
    shaken = augment(inputs.copy(), counts, np.random.default_rng(2), rotate=False)
    assert 0 < np.abs(shaken[:2] - inputs[:2]).max() <= 0.05 + 1e-6
    assert np.all(shaken[2] == 0)                                          # too small: still zeros


def test_edge_features_are_standardised_with_the_training_statistics():
    _, arrays = _graph(np.random.default_rng(4))
    mean, std = edge_statistics(arrays["edge_features"])
    z = standardise(arrays["edge_features"], mean, std)
    np.testing.assert_allclose(z.mean(axis=0), 0, atol=1e-9)
    assert np.all((np.abs(z.std(axis=0) - 1) < 1e-9) | (arrays["edge_features"].std(axis=0) == 0))


def test_a_training_sample_is_a_union_of_neighbourhoods_cut_at_512_large_superpoints():
    from pcss.points.spg_data import subsample_graph
    n = 3000
    sizes = np.where(np.arange(n) % 3 == 0, 10, 100)          # a third too small to embed
    source = np.concatenate([np.arange(n - 1), np.arange(1, n)])   # a chain, both ways
    target = np.concatenate([np.arange(1, n), np.arange(n - 1)])
    rng = np.random.default_rng(0)
    kept, edges = subsample_graph(sizes, source, target, rng, neighbourhoods=100, order=3)
    assert (sizes[kept] >= 40).sum() <= 512 and len(set(kept.tolist())) == len(kept)
    inside = set(kept.tolist())
    assert all(source[e] in inside and target[e] in inside for e in edges)
    everything = set(np.flatnonzero(np.isin(source, kept) & np.isin(target, kept)).tolist())
    assert set(edges.tolist()) == everything
    # without the cut: every kept superpoint lies within 3 hops of one of 100 centres
    kept_all, _ = subsample_graph(sizes, source, target, np.random.default_rng(1), neighbourhoods=100,
                                  order=3, max_big=0)
    assert len(kept_all) <= 100 * 7 and len(kept_all) > 100
    whole, all_edges = subsample_graph(sizes, source, target, rng, neighbourhoods=0, max_big=0)
    assert len(whole) == n and len(all_edges) == len(source)
