"""The Chapter 3 networks (pcss.range.networks): shapes at the thesis sizes and odd ones, the
published parameter counts, SegNet's pooling indices, SegUNet3D as the sum of its streams, a tiny
training that learns, determinism, BN folding."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest
import torch
import torch.nn.functional as F

from pcss.range import networks
from pcss.range.networks import (NETWORKS, SegNet, UNet, build_network, count_parameters,
                                 fuse_for_inference)
from pcss.train import build_loss

NAMES = ("unet", "segnet", "segunet3d", "squeezesegv2", "pointseg", "salsanext")
# base_channels 64 (as published), 5 input bands, 20 classes. References: milesial/Pytorch-UNet
# ≈ 31.0 M, SegNet-Tutorial ≈ 29.5 M (its convolutions have biases as well as BN; ours have none),
# TiagoCortinhal/SalsaNext 6,711,572 exactly. SqueezeSegV2 and PointSeg publish no count: theirs are
# pinned so that an accidental change of the architecture is seen.
PUBLISHED_COUNTS = {"unet": 31_040_020, "segnet": 29_447_764, "segunet3d": 60_487_784,
                    "squeezesegv2": 924_264, "pointseg": 3_351_060, "salsanext": 6_711_572}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def small(name: str, in_channels: int = 5, n_classes: int = 20, base: int = 4, seed: int = 0, **options):
    torch.manual_seed(seed)
    return build_network(name, in_channels, n_classes, base_channels=base, **options)


def test_registry_and_unknown_name():
    assert set(NAMES) <= set(NETWORKS)
    assert set(NETWORKS) == set(NAMES)
    with pytest.raises(ValueError, match="known: .*segnet.*segunet3d.*unet"):
        build_network("deeplab", 5, 20)
    with pytest.raises(ValueError, match="pad_mode"):
        build_network("unet", 5, 20, pad_mode="mirror")
    with pytest.raises(ValueError, match="base_channels"):
        build_network("segnet", 5, 20, base_channels=0)


@pytest.mark.parametrize("name", NAMES)
def test_published_parameter_counts(name):
    with torch.device("meta"):  # no weights allocated, no forward
        model = build_network(name, 5, 20)
    n = count_parameters(model)
    print(f"{name}: {n:,} trainable parameters (base 64, 5 bands, 20 classes)")
    assert n == PUBLISHED_COUNTS[name]


def test_squeezesegv2_crf_adds_only_its_compatibility_matrix():
    with torch.device("meta"):
        plain, with_crf = build_network("squeezesegv2", 5, 20), build_network("squeezesegv2", 5, 20, crf=True)
    assert count_parameters(with_crf) - count_parameters(plain) == 20 * 20


@pytest.mark.parametrize("name, base", [("squeezesegv2", 5), ("pointseg", 1), ("salsanext", 6)])
def test_base_channels_the_architecture_cannot_take_are_refused(name, base):
    with pytest.raises(ValueError, match="base_channels"):
        build_network(name, 5, 20, base_channels=base)


def test_the_squeezeseg_networks_downsample_only_the_width():
    model = small("squeezesegv2", base=4).eval()
    shapes = []
    hooks = [f.register_forward_hook(lambda m, i, o: shapes.append(tuple(o.shape[-2:]))) for f in model.encoder]
    with torch.inference_mode():
        model(torch.randn(1, 5, 64, 512))
    for h in hooks:
        h.remove()
    assert shapes == [(64, 128)] * 2 + [(64, 64)] * 2 + [(64, 32)] * 4


def test_segunet3d_has_the_parameters_of_both_streams():
    assert PUBLISHED_COUNTS["segunet3d"] == PUBLISHED_COUNTS["unet"] + PUBLISHED_COUNTS["segnet"]
    assert 30.5e6 < PUBLISHED_COUNTS["unet"] < 31.5e6 and 29.0e6 < PUBLISHED_COUNTS["segnet"] < 30.0e6


def test_widths_scale_with_base_channels():
    with torch.device("meta"):
        full, half = UNet(5, 20, 64), UNet(5, 20, 32)
    assert full.downs[-1][1][1][0].out_channels == 1024 and half.downs[-1][1][1][0].out_channels == 512
    assert count_parameters(half) < count_parameters(full) / 3.5  # ~1/4: the widths enter squared


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("size", [(64, 512), (64, 1024), (64, 2048), (64, 100), (40, 300), (7, 9)])
def test_output_shape(name, size):
    model = small(name, base=4).eval()
    with torch.inference_mode():
        out = model(torch.randn(1, 5, *size))
    assert out.shape == (1, 20, *size)
    assert torch.isfinite(out).all()


@pytest.mark.parametrize("pad_mode", ["reflect", "circular", "replicate"])
def test_other_padding_modes(pad_mode):
    model = small("segunet3d", base=4, pad_mode=pad_mode).eval()
    with torch.inference_mode():
        assert model(torch.randn(2, 5, 40, 300)).shape == (2, 20, 40, 300)


def test_wrong_input_channels_is_an_error():
    with pytest.raises(ValueError, match=r"expects \(B, 5, H, W\)"):
        small("unet")(torch.randn(1, 3, 64, 64))


def test_segnet_unpools_at_the_encoder_indices():
    model = small("segnet", base=4).eval()
    pooled, unpooled = {}, {}
    hooks = [pool.register_forward_hook(lambda m, i, o, k=k: pooled.__setitem__(k, o))
             for k, pool in enumerate(model.pools)]
    hooks += [unpool.register_forward_hook(lambda m, i, o, k=k: unpooled.__setitem__(k, (i, o)))
              for k, unpool in enumerate(model.unpools)]
    with torch.inference_mode():
        model(torch.randn(2, 5, 64, 128))
    for h in hooks:
        h.remove()
    assert sorted(pooled) == sorted(unpooled) == [0, 1, 2, 3, 4]
    assert pooled[4][0].shape[-2:] == (2, 4)  # five pools: 64 rows -> 2
    for k in range(5):
        (values, indices), out = unpooled[k]
        assert indices is pooled[k][1]  # the very tensor the matching pool returned
        flat = out.flatten(2)
        hit = torch.zeros_like(flat, dtype=torch.bool).scatter_(2, indices.flatten(2), True)
        assert hit.sum() == indices.numel()  # one argmax per 2×2 window, all distinct
        assert (flat[~hit] == 0).all()  # sparse: nonzero only where the maxima came from
        assert torch.equal(flat.gather(2, indices.flatten(2)), values.flatten(2))


@pytest.mark.parametrize("size", [(64, 128), (40, 300)])
def test_segunet3d_is_the_sum_of_its_streams(size):
    model = small("segunet3d", base=4, seed=1).eval()
    torch.manual_seed(2)
    unet, segnet = UNet(5, 20, 4).eval(), SegNet(5, 20, 4).eval()
    unet.load_state_dict(model.unet.state_dict())
    segnet.load_state_dict(model.segnet.state_dict())
    x = torch.randn(2, 5, *size)
    with torch.inference_mode():
        assert torch.equal(model(x), unet(x) + segnet(x))


def synthetic_batch(seed: int = 0, n: int = 4, size=(32, 64), block: int = 8):
    """Five noisy bands over a map of 3 classes in 8×8 blocks: band c is 2 higher where the class is c."""
    g = torch.Generator().manual_seed(seed)
    coarse = torch.randint(0, 3, (n, size[0] // block, size[1] // block), generator=g)
    y = coarse.repeat_interleave(block, 1).repeat_interleave(block, 2)
    x = torch.randn(n, 5, *size, generator=g)
    x[:, :3] += 2 * F.one_hot(y, 3).permute(0, 3, 1, 2)
    return x, y


def train(model, steps: int, lr: float = 0.01, data_seed: int = 0):
    """Adam steps with the network's own loss (focal for SqueezeSegV2, CE + Lovász for SalsaNext).
    Adam, not SGD with momentum: SGD at lr 0.1 left the ratio below anywhere from 0.09 to 0.85
    by seed, so any floor on it hinged on the CPU's float path."""
    x, y = synthetic_batch(seed=data_seed)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    criterion = build_loss(model.loss, None)
    model.train()
    losses = []
    for _ in range(steps):
        opt.zero_grad(set_to_none=True)
        loss = criterion(model(x), y)
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return losses


STEPS = 40
TINY_BASE = 8   # at base 4 SegNet's bottleneck left its ratio at 0.29 +- 0.18 by seed; at 8, 0.05 +- 0.10


@pytest.mark.parametrize("name", NAMES)
def test_tiny_training_lowers_the_loss(name):
    """Each network with its own loss learns the banded blocks: within 40 steps the loss falls
    below 0.8 of the first (an untrained network stays at 1; dropout alone moves it a few %).
    Measured (benchmarks/threshold_spread.py range_tiny_training: 6 seeds of weights and data x
    1 / 2 threads), the lowest loss over the first, mean +- sd (max): see RATIO_SPREAD."""
    losses = train(small(name, n_classes=3, base=TINY_BASE), steps=STEPS)
    assert all(map(lambda v: v == v, losses))  # no NaN
    assert min(losses) < 0.8 * losses[0], (RATIO_SPREAD[name], losses)


# benchmarks/threshold_spread.py range_tiny_training (4 seeds x 1 / 2 threads): mean +- sd (max)
# of the lowest loss over the first; 0.8 lies 9.5-990 sd above each mean.
RATIO_SPREAD = {"unet": "0.039 +- 0.016 (0.058)", "segnet": "0.018 +- 0.005 (0.027)",
                "segunet3d": "0.006 +- 0.001 (0.007)", "squeezesegv2": "0.127 +- 0.015 (0.147)",
                "pointseg": "0.186 +- 0.019 (0.208)", "salsanext": "0.221 +- 0.061 (0.319)"}


@pytest.mark.parametrize("name", NAMES)
def test_deterministic_on_cpu_with_a_seed(name):
    torch.set_num_threads(2)  # the fixture puts the number back
    runs = []
    for _ in range(2):
        model = small(name, n_classes=3, base=4, seed=7)
        losses = train(model, steps=3)
        with torch.inference_mode():
            runs.append((losses, model.eval()(synthetic_batch(seed=1, n=1)[0])))
    assert runs[0][0] == runs[1][0]
    assert torch.equal(runs[0][1], runs[1][1])


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("channels_last", [False, True])
def test_fused_inference_copy_matches_eval(name, channels_last):
    model = small(name, base=4)
    train(model, steps=2)  # BN running statistics away from (0, 1)
    model.eval()
    fused = fuse_for_inference(model)
    assert not any(isinstance(a, torch.nn.Conv2d) and isinstance(b, torch.nn.BatchNorm2d)
                   for m in fused.modules() if isinstance(m, torch.nn.Sequential) for a, b in zip(m, m[1:]))
    # the original is untouched (SalsaNext's BN follows its LeakyReLU: nothing to fold; PointSeg has no BN)
    assert sum(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules()) >= \
        sum(isinstance(m, torch.nn.BatchNorm2d) for m in fused.modules())
    x = torch.randn(1, 5, 40, 100)
    if channels_last:
        fused, xin = fused.to(memory_format=torch.channels_last), x.contiguous(memory_format=torch.channels_last)
    else:
        xin = x
    with torch.inference_mode():
        ref, out = model(x), fused(xin)
    assert torch.allclose(out, ref, atol=1e-4 * ref.abs().max().item())


def test_networks_import_only_torch_and_the_standard_library():
    folder = Path(networks.__file__).parent
    allowed = set(sys.stdlib_module_names) | {"torch"}
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                roots = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                roots = [node.module.split(".")[0]]
            else:
                continue
            assert set(roots) <= allowed, f"{path.name} line {node.lineno} imports {roots}"
