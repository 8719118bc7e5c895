"""RandLA-Net (pcss.points.randlanet): the gathers, the local spatial encoding and the attentive
pooling against hand-computed values, the reference's parameter count, shapes, and parity with
Open3D-ML's RandLANet (same weights -> same outputs), which runs where Open3D-ML imports."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pcss.points.randlanet import (AttentivePooling, RandLANet, count_parameters, from_open3d_ml, gather,
                                   relative_position)
from pcss.points.sampling import layer_indices

TORONTO3D = dict(in_channels=6, n_classes=8)   # xyz + RGB, Toronto-3D's 8 classes


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def batch_inputs(n=1024, batch=2, channels=6, k=4, ratios=(4, 4, 4, 4, 2), seed=0):
    """A batch as the data loader makes it: shuffled random clouds, their layer indices (the last
    layer holds n / 256 points: at least k)."""
    rng = np.random.default_rng(seed)
    layers = []
    feats = []
    for _ in range(batch):
        xyz = rng.random((n, 3)).astype(np.float32) * 5
        layers.append(layer_indices(xyz, k=k, ratios=ratios))
        feats.append(np.concatenate([xyz, rng.random((n, channels - 3)).astype(np.float32)], axis=1))

    def stack(name, dtype):
        return [torch.from_numpy(np.stack([getattr(L, name)[i] for L in layers])).to(dtype)
                for i in range(len(ratios))]

    return (torch.from_numpy(np.stack(feats)), stack("xyz", torch.float32), stack("neighbours", torch.int64),
            stack("pool", torch.int64), stack("upsample", torch.int64))


def test_gather_takes_each_samples_own_points():
    features = torch.arange(2 * 4 * 3, dtype=torch.float32).view(2, 4, 3)
    index = torch.tensor([[[3, 0]], [[1, 1]]])                       # (B=2, M=1, K=2)
    out = gather(features, index)
    assert out.shape == (2, 1, 2, 3)
    assert torch.equal(out[0, 0, 0], features[0, 3]) and torch.equal(out[0, 0, 1], features[0, 0])
    assert torch.equal(out[1, 0, 0], features[1, 1])                 # sample 1's point 1, not sample 0's


def test_relative_position_is_distance_offset_centre_neighbour():
    coords = torch.tensor([[[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]]])       # (1, 2, 3)
    neighbours = torch.tensor([[[0, 1], [1, 0]]])                      # each point: itself, the other
    enc = relative_position(coords, neighbours)
    assert enc.shape == (1, 2, 2, 10)
    # point 0 with neighbour 1: |p0 - p1| = 5, p0 - p1 = (-3, -4, 0), p0, p1
    np.testing.assert_allclose(enc[0, 0, 1].numpy(), [5, -3, -4, 0, 0, 0, 0, 3, 4, 0])
    np.testing.assert_allclose(enc[0, 1, 1].numpy(), [5, 3, 4, 0, 3, 4, 0, 0, 0, 0])
    np.testing.assert_allclose(enc[0, 0, 0].numpy(), [0] * 10)        # itself: no offset


def test_attentive_pooling_is_the_softmax_weighted_sum_then_the_mlp():
    pool = AttentivePooling(1, 1).eval()
    with torch.no_grad():
        pool.score.weight.fill_(1.0), pool.score.bias.zero_()
        pool.mlp.linear.weight.fill_(2.0), pool.mlp.linear.bias.fill_(-1.0)
    x = torch.tensor([0.0, math.log(3.0)]).view(1, 1, 2, 1)            # one point, k = 2 neighbours
    # scores softmax([0, ln 3]) = [1/4, 3/4]; sum = 3/4 ln 3; mlp: 2 s - 1, BN (eval, mean 0, var 1), LeakyReLU 0.2
    s = 0.75 * math.log(3.0)
    expected = (2 * s - 1) / math.sqrt(1 + 1e-6)
    expected = expected if expected > 0 else 0.2 * expected
    assert pool(x).item() == pytest.approx(expected, rel=1e-6)
    with torch.no_grad():
        pool.score.weight.fill_(-1.0)                                  # the other neighbour now dominates
    s = 0.25 * math.log(3.0)
    assert pool(x).item() == pytest.approx(0.2 * (2 * s - 1) / math.sqrt(1 + 1e-6), rel=1e-6)


def test_toronto3d_configuration_has_the_reference_parameter_count():
    with torch.device("meta"):
        model = RandLANet(**TORONTO3D)
    n = count_parameters(model)
    print(f"RandLA-Net (in 6, 8 classes, dims 16-512): {n:,} parameters (Open3D-ML: 4,994,928)")
    assert n == 4_994_928


def test_output_is_class_logits_per_point_and_layer_counts_are_checked():
    model = RandLANet(6, 5, dims=(8, 16, 32, 64, 128)).eval()
    inputs = batch_inputs()
    with torch.inference_mode():
        out = model(*inputs)
    assert out.shape == (2, 5, 1024) and torch.isfinite(out).all()
    with pytest.raises(ValueError, match="5 layers"):
        model(inputs[0], *(x[:4] for x in inputs[1:]))
    with pytest.raises(ValueError, match=r"\(B, N, 6\)"):
        model(inputs[0][..., :3], *inputs[1:])


def test_a_point_depends_only_on_its_own_sample():
    model = RandLANet(6, 5, dims=(8, 16, 32, 64, 128)).eval()
    features, *rest = batch_inputs()
    with torch.inference_mode():
        before = model(features, *rest)
        changed = features.clone()
        changed[1] += 1.0
        after = model(changed, *rest)
    assert torch.equal(before[0], after[0]) and not torch.equal(before[1], after[1])



def test_cpu_inference_in_blocks_of_points_is_bit_identical(monkeypatch):
    """Without autograd on the CPU each local feature aggregation runs over blocks of points
    (randlanet.point_blocks): the same outputs, bit for bit, as one block; training is one block."""
    import pcss.points.randlanet as randlanet

    torch.manual_seed(0)
    model = RandLANet(6, 5, dims=(8, 16, 32, 64, 128)).eval()
    inputs = batch_inputs()
    with torch.inference_mode():
        whole = model(*inputs)
        monkeypatch.setattr(randlanet, "BLOCK_ELEMENTS", 2 ** 12)     # blocks of 32 points, ragged ends
        assert len(randlanet.point_blocks(inputs[2][0], 16)) == math.ceil(1024 / 32)
        blocked = model(*inputs)
    assert torch.equal(blocked, whole)
    assert len(randlanet.point_blocks(inputs[2][0], 16)) == 1           # autograd records: one block

def fit_halves(seed: int = 0, steps: int = 25) -> list[float]:
    """Adam steps fitting the left / right half of a batch of clouds: the losses."""
    torch.manual_seed(seed)
    model = RandLANet(6, 2, dims=(8, 16, 32, 64, 128))
    features, *rest = batch_inputs(seed=seed)
    target = (features[..., 0] > 2.5).long()                          # left / right half of the cloud
    opt = torch.optim.Adam(model.parameters(), lr=0.01)
    losses = []
    for _ in range(steps):
        opt.zero_grad()
        loss = torch.nn.functional.cross_entropy(model(features, *rest), target)
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return losses


def test_a_few_steps_fit_a_labelling_of_the_points():
    losses = fit_halves()
    # benchmarks/threshold_spread.py randlanet_steps (4 seeds x 1 / 2 threads): 0.040 +- 0.018,
    # 0.021-0.062 (26 sd below 0.5); an untrained network stays at 1
    assert losses[-1] < 0.5 * losses[0], losses


def test_open3d_ml_weights_give_the_same_outputs():
    """Parity with the reference, never skipped: environment.lock installs open3d-cpu, so a
    missing or failing import (an ABI mismatch with the pinned torch) fails."""
    from open3d.ml.torch import models
    torch.manual_seed(0)
    theirs = models.RandLANet(num_neighbors=16, num_layers=5, num_points=65536, num_classes=8,
                                   ignored_label_inds=[0], sub_sampling_ratio=[4, 4, 4, 4, 2], in_channels=6,
                                   dim_features=8, dim_output=[16, 64, 128, 256, 512], grid_size=0.05)
    theirs.device = torch.device("cpu")            # set by Open3D-ML's pipelines, not by the model
    ours = RandLANet(**TORONTO3D)
    assert count_parameters(ours) == sum(p.numel() for p in theirs.parameters() if p.requires_grad)
    ours.load_state_dict(from_open3d_ml(theirs.state_dict(), ours))
    features, coords, neighbours, pool, upsample = batch_inputs(n=4096, k=16)
    theirs.eval(), ours.eval()
    with torch.inference_mode():
        reference = theirs({"features": features, "coords": coords, "neighbor_indices": neighbours,
                            "sub_idx": pool, "interp_idx": upsample})
        mine = ours(features, coords, neighbours, pool, upsample).transpose(1, 2)
    assert mine.shape == reference.shape == (2, 4096, 8)
    torch.testing.assert_close(mine, reference, atol=1e-5, rtol=1e-4)
