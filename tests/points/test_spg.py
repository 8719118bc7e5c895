"""Superpoint Graph's network in pure torch (``pcss.points.spg``): its parameter count against
the reference's layer widths, the zero embedding of small superpoints, mean messages, and a
toy graph it learns."""

from __future__ import annotations

import torch

from pcss.points.spg import SpgConfig, SuperpointGraphNet, mean_messages
from pcss.train.publish import count_parameters


def test_the_parameter_count_is_the_references():
    # Semantic3D's configuration (learning/main.py defaults, model_config gru_10,f_8, 11 point
    # channels, 13 edge features, 8 classes), layer by layer (weights + biases, batch norm 2 x width):
    #   spatial transformer: convs 11->64->64->128 (768 + 4,160 + 8,320 + BN 512) = 13,760;
    #     fcs 128->128->64 (16,512 + 8,256 + BN 384) = 25,152; projection 64->4: 260   -> 39,172
    #   point layers 11->64->64->128->128->256: 768 + 4,160 + 8,320 + 16,512 + 33,024
    #     + BN 1,280 = 64,064; head 257->256->64->32: 66,048 + 16,448 + 2,080 + BN 640 = 85,216
    #   filter network 13->32->128->64->32 (no bias last): 448 + 4,224 + 8,256 + BN 128 + 2,048 = 15,104
    #   GRU cell 32->32: 2 x (3 x 32 x 32 + 3 x 32) = 6,336; input gate 32->32: 1,056
    #   classifier 352->8: 2,824
    #   total 39,172 + 64,064 + 85,216 + 15,104 + 7,392 + 2,824 = 213,772 (the notes: ~213.8k)
    assert count_parameters(SuperpointGraphNet(SpgConfig())) == 213_772


def _graph(n_sp=6, points=32, features=11, seed=0):
    g = torch.Generator().manual_seed(seed)
    pts = torch.randn(n_sp, features, points, generator=g)
    source = torch.tensor([0, 1, 1, 2, 3, 4])
    target = torch.tensor([1, 0, 2, 1, 4, 3])
    return pts, torch.rand(n_sp, generator=g) + 0.5, source, target, torch.randn(6, 13, generator=g)


def test_small_superpoints_get_a_zero_embedding():
    torch.manual_seed(0)
    model = SuperpointGraphNet(SpgConfig(classes=3)).eval()
    pts, diameter, source, target, edges = _graph()
    counts = torch.tensor([100, 100, 100, 100, 10, 10])
    with torch.no_grad():
        logits = model(pts, diameter, counts, source, target, edges)
        pts2 = pts.clone()
        pts2[4:] = torch.randn(2, 11, 32)      # what a small superpoint holds does not matter
        again = model(pts2, diameter, counts, source, target, edges)
    assert logits.shape == (6, 3)
    torch.testing.assert_close(logits[5], again[5])
    assert not torch.allclose(logits[0], logits[5])


def test_messages_are_the_weighted_mean_over_a_superpoints_superedges():
    h = torch.tensor([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    source, target = torch.tensor([0, 0, 1]), torch.tensor([1, 2, 0])
    weight = torch.tensor([[1.0, 1.0], [2.0, 0.0], [0.5, 0.5]])
    out = mean_messages(h, source, target, weight)
    torch.testing.assert_close(out, torch.tensor([[(3 + 10) / 2, (4 + 0) / 2], [0.5, 1.0], [0.0, 0.0]]))


def test_a_toy_graph_is_learned():
    """Two kinds of superpoint (flat or round clouds) on a chain graph: 60 steps of Adam fit them."""
    torch.manual_seed(0)
    n = 16
    g = torch.Generator().manual_seed(1)
    labels = torch.arange(n) % 2
    pts = torch.randn(n, 11, 64, generator=g)
    pts[labels == 0, 2] *= 0.01                  # flat in z
    source = torch.cat([torch.arange(n - 1), torch.arange(1, n)])
    target = torch.cat([torch.arange(1, n), torch.arange(n - 1)])
    edges = torch.randn(source.numel(), 13, generator=g)
    model = SuperpointGraphNet(SpgConfig(classes=2, iterations=3))
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-2)
    counts = torch.full((n,), 64)
    losses = []
    for _ in range(60):
        optimiser.zero_grad()
        loss = torch.nn.functional.cross_entropy(model(pts, torch.ones(n), counts, source, target, edges), labels)
        loss.backward()
        optimiser.step()
        losses.append(loss.item())
    model.eval()
    with torch.no_grad():
        accuracy = (model(pts, torch.ones(n), counts, source, target, edges).argmax(1) == labels).float().mean()
    # separable by construction; measured over seeds 0-4 (data and weights) x 1 / 2 torch threads:
    # last / first loss < 1e-4 and accuracy 1.0 in every run (the bar: 0.25)
    assert losses[-1] < 0.25 * losses[0] and accuracy == 1.0
