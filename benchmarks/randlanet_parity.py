"""RandLA-Net: pcss's pure-torch network against Open3D-ML's RandLANet, and its own throughput.

    .venv/bin/python benchmarks/randlanet_parity.py [--points 65536] [--batch 2] [--threads 2]
        [--repeat 5] [--device cpu|cuda] [--no-memory] [--no-cloud] [--cloud-only]
        [--cloud-points 1000000] [--cloud-repeat 3] [--inference-batch 4] [--quick]

1. Parity (needs Open3D-ML: `open3d-cpu[ml]==0.20.0` and tensorboard, in environment.lock as a
   reference, not a need of pcss): both networks built with the Toronto-3D configuration (in_channels
   6 = xyz + RGB, 8 classes, k 16, five layers, ratios 4 4 4 4 2, widths 16 64 128 256 512), ours
   loaded with Open3D-ML's weights (``pcss.points.randlanet.from_open3d_ml``). Printed: the parameter
   counts (equal), the output shapes (equal), the largest output difference in eval mode, and the
   forward + backward time of one training step on the same batch (``--batch`` samples of
   ``--points`` points with their layer indices), the two alternating, ``--repeat`` times after a
   warm-up: median and spread (min-max) of each, and the ratio ours / theirs. Target: <= 1.0.
2. Training throughput: points per second of one step of ours (forward, cross-entropy, backward, Adam),
   and the data loader's share: the layer indices of one sample (``layer_indices``, cKDTree).
3. Peak memory of one training step at ``--points`` x ``--batch``: on CPU the growth of the peak
   resident memory of a fresh process over its memory before the step (VmHWM), on CUDA
   ``torch.cuda.max_memory_allocated``.
4. Whole-cloud inference, pcss against Open3D-ML (``--no-cloud`` skips it, ``--cloud-only`` runs
   only it): a synthetic street of ``--cloud-points`` points (xyz + RGB), one Open3D-ML RandLANet
   with seeded weights (its Toronto-3D configuration, ``augment`` recenter + linear normalize, patches
   of ``--points``), pcss's network loaded with them (``from_open3d_ml``); pcss's
   ``predict_split`` against Open3D-ML's ``SemanticSegmentation.run_inference``, both from the raw
   cloud to a label per point (grid 0.05 m, spatially regular sampling, votes smoothed 0.95 until
   every possibility passes 0.5), both with ``--inference-batch`` patches per network call and
   ``--threads`` torch threads. Each run is a fresh process: one untimed warm-up pass (over a cloud
   of 2 x ``--points`` points), then the timed pass; the two contenders alternate ``--cloud-repeat``
   times. Printed: the median wall time of each and the ratio Open3D-ML / pcss (target >= 2.0), the
   share of points given the same label by both (target >= 0.99), beside the share two pcss passes
   with different sampler seeds agree on (what random sampling alone changes), and each process's
   peak resident memory (VmHWM) and its growth over the process before the passes (cloud and
   network loaded). The weights are trained first (``--train-steps``, by pcss's training loop on
   another street; 0 keeps the seeded, untrained ones): with untrained weights every class is about
   as likely everywhere, and the random patch order alone changes a few % of the labels.

``--quick``: 16,384 points, 3 repeats, no memory step, a 200,000-point cloud, one cloud round.
Exit status 1 when ours is slower than Open3D-ML's (ratio > 1.0) or the whole-cloud targets are
missed, 2 when Open3D-ML is not importable (the rest still runs).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

from pcss.points.data import Cloud, SamplingConfig, predict_split  # noqa: E402
from pcss.points.randlanet import RandLANet, count_parameters, from_open3d_ml  # noqa: E402
from pcss.points.sampling import layer_indices  # noqa: E402

RATIOS, K, IN_CHANNELS, CLASSES = (4, 4, 4, 4, 2), 16, 6, 8
TARGET = 1.0
CLOUD_SPEEDUP, CLOUD_AGREEMENT = 2.0, 0.99       # whole-cloud targets: Open3D-ML / pcss time, same labels
# Open3D-ML's Toronto-3D configuration's test-time preprocessing (randlanet_toronto3d.yml)
TORONTO3D_AUGMENT = {"recenter": {"dim": [0, 1, 2]}, "normalize": {"points": {"method": "linear"}}}


def log(line: str = "") -> None:
    print(line, flush=True)


def synthetic_street(n: int, seed: int = 0, coloured: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """xyz (metres), RGB (0-255) and labels of a street-like cloud: ground, two facades, poles.
    RGB is noise, or with ``coloured`` a colour per class with noise (as a street's asphalt,
    walls and poles differ); xyz and labels are the same either way."""
    rng = np.random.default_rng(seed)
    kind = rng.choice(4, size=n, p=[0.5, 0.2, 0.2, 0.1])
    x, y = rng.uniform(0, 60, n), rng.uniform(-10, 10, n)
    z = np.where(kind == 0, rng.normal(0, 0.02, n), rng.uniform(0, 12, n))
    y = np.where(kind == 1, -10 + rng.normal(0, 0.05, n), np.where(kind == 2, 10 + rng.normal(0, 0.05, n), y))
    poles = kind == 3
    x[poles] = np.round(x[poles] / 10) * 10 + rng.normal(0, 0.1, poles.sum())
    y[poles] = 6 + rng.normal(0, 0.1, poles.sum())
    z[poles] = rng.uniform(0, 6, poles.sum())
    xyz = np.column_stack([x, y, z]).astype(np.float32)
    rgb = (rng.random((n, 3)) * 255).astype(np.float32)
    if coloured:
        palette = np.array([[90, 90, 95], [200, 170, 140], [150, 160, 190], [60, 60, 40]], np.float32)
        rgb = np.clip(palette[kind] + rng.normal(0, 30, (n, 3)), 0, 255).astype(np.float32)
    return xyz, rgb, kind.astype(np.int64)


def sample_batch(points: int, batch: int, seed: int = 0):
    """``batch`` samples of ``points`` points: (features, coords, neighbours, pool, upsample, labels)
    as tensors, and the seconds the layer indices of one sample took."""
    xyz, rgb, labels = synthetic_street(points * batch, seed)
    layers, feats, targets, seconds = [], [], [], []
    for b in range(batch):
        part = slice(b * points, (b + 1) * points)
        t0 = time.perf_counter()
        layers.append(layer_indices(xyz[part], k=K, ratios=RATIOS, workers=-1))
        seconds.append(time.perf_counter() - t0)
        feats.append(np.concatenate([xyz[part], rgb[part]], axis=1))
        targets.append(labels[part])

    def stack(name, dtype):
        return [torch.from_numpy(np.stack([getattr(L, name)[i] for L in layers])).to(dtype) for i in range(len(RATIOS))]

    return ((torch.from_numpy(np.stack(feats)), stack("xyz", torch.float32), stack("neighbours", torch.int64),
             stack("pool", torch.int64), stack("upsample", torch.int64), torch.from_numpy(np.stack(targets))),
            statistics.median(seconds))


def open3d_ml_model(num_points: int = 65536):
    try:
        from open3d.ml.torch import models
    except ImportError as exc:
        log(f"Open3D-ML is not importable ({exc}): parity skipped")
        return None
    model = models.RandLANet(num_neighbors=K, num_layers=5, num_points=num_points, num_classes=CLASSES,
                             ignored_label_inds=[0], sub_sampling_ratio=list(RATIOS), in_channels=IN_CHANNELS,
                             dim_features=8, dim_output=[16, 64, 128, 256, 512], grid_size=0.05,
                             augment=TORONTO3D_AUGMENT)
    model.device = torch.device("cpu")  # Open3D-ML's pipelines set it; the model alone does not
    return model


def step_seconds(run, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()
        out.append(time.perf_counter() - t0)
    return out


def parity(args, batch, device) -> int:
    theirs = open3d_ml_model()
    if theirs is None:
        return 2
    torch.manual_seed(0)
    ours = RandLANet(IN_CHANNELS, CLASSES)
    ours.load_state_dict(from_open3d_ml(theirs.state_dict(), ours))
    features, coords, neighbours, pool, upsample, labels = batch
    n_ours, n_theirs = count_parameters(ours), sum(p.numel() for p in theirs.parameters() if p.requires_grad)
    log(f"parameters: ours {n_ours:,}, Open3D-ML {n_theirs:,} ({'equal' if n_ours == n_theirs else 'DIFFERENT'})")
    their_inputs = {"features": features, "coords": coords, "neighbor_indices": neighbours, "sub_idx": pool,
                    "interp_idx": upsample}
    theirs.eval(), ours.eval()
    with torch.inference_mode():
        reference = theirs(their_inputs)
        mine = ours(features, coords, neighbours, pool, upsample).transpose(1, 2)
    log(f"output: ours {tuple(mine.shape)}, Open3D-ML {tuple(reference.shape)}; same weights, eval mode: "
        f"max |difference| {(mine - reference).abs().max().item():.2e} (max |output| {reference.abs().max().item():.2f})")
    theirs.train(), ours.train()

    def run_theirs():
        theirs.zero_grad(set_to_none=True)
        F.cross_entropy(theirs(their_inputs).transpose(1, 2), labels).backward()

    def run_ours():
        ours.zero_grad(set_to_none=True)
        F.cross_entropy(ours(features, coords, neighbours, pool, upsample), labels).backward()

    run_theirs(), run_ours()  # warm-up
    times = {"theirs": [], "ours": []}
    for _ in range(args.repeat):  # alternating, so that a busy machine slows both alike
        times["theirs"] += step_seconds(run_theirs, 1)
        times["ours"] += step_seconds(run_ours, 1)
    med = {k: statistics.median(v) for k, v in times.items()}
    for k in ("ours", "theirs"):
        log(f"forward + backward, {k:6s}: median {med[k]:.3f} s  (min {min(times[k]):.3f}, max {max(times[k]):.3f}, "
            f"{len(times[k])} runs)")
    ratio = med["ours"] / med["theirs"]
    log(f"ours / Open3D-ML: {ratio:.2f}x (target <= {TARGET})")
    return 0 if ratio <= TARGET else 1


def throughput(args, batch, prep_seconds, device) -> None:
    torch.manual_seed(0)
    model = RandLANet(IN_CHANNELS, CLASSES).to(device)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    features, coords, neighbours, pool, upsample, labels = (
        x.to(device) if torch.is_tensor(x) else [t.to(device) for t in x] for x in batch)

    def step():
        opt.zero_grad(set_to_none=True)
        F.cross_entropy(model(features, coords, neighbours, pool, upsample), labels).backward()
        opt.step()
        if device.type == "cuda":
            torch.cuda.synchronize(device)

    step()
    seconds = statistics.median(step_seconds(step, args.repeat))
    points = args.batch * args.points
    log(f"training step (ours, Adam): {seconds:.3f} s for {args.batch} x {args.points:,} points = "
        f"{points / seconds:,.0f} points/s; the layer indices of one sample take {prep_seconds:.3f} s "
        f"({100 * prep_seconds * args.batch / seconds:.0f} % of a step if prepared serially)")


def memory_child(spec: dict) -> None:
    torch.set_num_threads(spec["threads"])
    batch, _ = sample_batch(spec["points"], spec["batch"])
    model = RandLANet(IN_CHANNELS, CLASSES)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    features, coords, neighbours, pool, upsample, labels = batch
    before = _status_mb("VmRSS")
    F.cross_entropy(model(features, coords, neighbours, pool, upsample), labels).backward()
    opt.step()
    print(json.dumps({"before_mb": before, "peak_mb": _status_mb("VmHWM")}), flush=True)


def _status_mb(key: str) -> float | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def memory(args, device) -> None:
    if device.type == "cuda":
        batch, _ = sample_batch(args.points, args.batch)
        model = RandLANet(IN_CHANNELS, CLASSES).to(device)
        features, coords, neighbours, pool, upsample, labels = (
            x.to(device) if torch.is_tensor(x) else [t.to(device) for t in x] for x in batch)
        torch.cuda.reset_peak_memory_stats(device)
        F.cross_entropy(model(features, coords, neighbours, pool, upsample), labels).backward()
        log(f"peak memory of one training step, {args.batch} x {args.points:,} points: "
            f"{torch.cuda.max_memory_allocated(device) / 2**20:,.0f} MB allocated on {device}")
        return
    spec = json.dumps({"points": args.points, "batch": args.batch, "threads": args.threads})
    done = subprocess.run([sys.executable, __file__, "--memory-child", spec], capture_output=True, text=True)
    if done.returncode != 0:
        log(f"memory step failed: {done.stderr.strip()[-400:]}")
        return
    r = json.loads(done.stdout.strip().splitlines()[-1])
    log(f"peak memory of one training step, {args.batch} x {args.points:,} points (CPU): peak RSS growth "
        f"{r['peak_mb'] - r['before_mb']:,.0f} MB (peak {r['peak_mb']:,.0f} MB)")


def whole_cloud(args, device) -> int:
    """Case 4: pcss's test pass against Open3D-ML's run_inference (module docstring)."""
    reference = open3d_ml_model(args.points)
    if reference is None:
        return 2
    with tempfile.TemporaryDirectory(prefix="pcss-cloud-") as tmp:
        weights = Path(tmp) / "open3d_ml.pt"
        state = reference.state_dict()                       # seeded in main(): torch.manual_seed(0)
        if args.train_steps:
            state = trained_state(args, state, Path(tmp) / "training", device)
        torch.save(state, weights)
        spec = {"cloud_points": args.cloud_points, "points": args.points, "threads": args.threads,
                "batch": args.inference_batch, "device": str(device), "weights": str(weights), "tmp": tmp,
                "coloured": bool(args.train_steps)}
        runs = {"pcss": [], "open3d-ml": []}
        for r in range(args.cloud_repeat):                    # alternating: a busy machine slows both alike
            for who in runs:
                runs[who].append(_cloud_run({**spec, "who": who, "seed": 0, "labels": f"{tmp}/{who}-{r}.npy"}))
        other_seed = _cloud_run({**spec, "who": "pcss", "seed": 1, "labels": f"{tmp}/pcss-seed1.npy"})
        if other_seed is None or any(run is None for done in runs.values() for run in done):
            return 1
        labels = {who: [np.load(run["labels"]) for run in done] for who, done in runs.items()}
        seed_labels = np.load(other_seed["labels"])
    return _cloud_report(args, runs, labels, seed_labels)


def trained_state(args, state: dict, workdir: Path, device) -> dict:
    """Open3D-ML's state dict of a network that has learned a street, as users' models have: pcss's
    RandLANet, started from the seeded weights, fitted by pcss's training loop for ``--train-steps``
    batches of 2 patches like the test pass's, on another synthetic street (seed 3), then written in
    Open3D-ML's layout. Both streets are coloured by class (``synthetic_street``). With untrained weights every class is about as likely anywhere, so which
    patches a point fell in decides its label, and two passes of one program disagree on a few %."""
    from pcss.points.data import TrainingSamples, subsample
    from pcss.train.config import TrainConfig
    from pcss.train.loop import fit

    xyz, rgb, labels = synthetic_street(args.train_points, seed=3, coloured=True)
    cfg = SamplingConfig(num_points=args.points, workers=args.threads)
    sub = subsample(Cloud(xyz, rgb, labels, ["r", "g", "b"], [str(c) for c in range(CLASSES)]), cfg)
    # batch norm statistics that follow the data within so few steps (the demo's reason, config.yaml):
    # with the reference's momentum the running statistics of 40 steps stay near their start, and
    # the network in eval mode labels every point one class
    model = RandLANet(IN_CHANNELS, CLASSES, bn_momentum=0.1)
    model.load_state_dict(from_open3d_ml(state, model))
    config = TrainConfig(epochs=1, optimizer="adam", lr=0.01, batch_size=2, seed=0, device=str(device),
                         threads=args.threads)
    t0 = time.perf_counter()
    history = fit(model, TrainingSamples(sub, 2 * args.train_steps, cfg, seed=0), None,
                  loss=torch.nn.CrossEntropyLoss(), config=config, workdir=workdir, n_classes=CLASSES, progress=False)
    log(f"whole cloud: weights trained by pcss's loop, {args.train_steps} steps of 2 x {args.points:,} points of "
        f"another street ({args.train_points:,} points, a colour per class): loss {history.epochs[-1]['train_loss']:.3f} "
        f"({time.perf_counter() - t0:.0f} s)")
    return to_open3d_ml(model.state_dict(), state)


def to_open3d_ml(ours: dict, theirs: dict) -> dict:
    """``from_open3d_ml``'s inverse: this network's state dict in Open3D-ML's names and shapes."""
    out = {}
    for (key, value), (their_key, like) in zip(ours.items(), theirs.items()):
        if like.dim() == 4:
            value = (value.T if their_key.startswith("decoder.") else value)[:, :, None, None]
        if value.shape != like.shape:
            raise ValueError(f"{key} {tuple(value.shape)} does not fit Open3D-ML's {their_key} {tuple(like.shape)}")
        out[their_key] = value.contiguous().clone()
    return out


def _cloud_run(spec: dict) -> dict | None:
    done = subprocess.run([sys.executable, __file__, "--cloud-child", json.dumps(spec)], capture_output=True, text=True)
    if done.returncode != 0:
        log(f"whole cloud, {spec['who']}: failed: {done.stderr.strip()[-600:]}")
        return None
    return {**json.loads(done.stdout.strip().splitlines()[-1]), "labels": spec["labels"]}


def _cloud_report(args, runs: dict, labels: dict, seed_labels: np.ndarray) -> int:
    med = {who: statistics.median(r["seconds"] for r in done) for who, done in runs.items()}
    ratio = med["open3d-ml"] / med["pcss"]
    same = float((labels["pcss"][0] == labels["open3d-ml"][0]).mean())
    seeds_same = float((labels["pcss"][0] == seed_labels).mean())
    truth = synthetic_street(args.cloud_points, seed=1)[2]
    right = {who: float((done[0] == truth).mean()) for who, done in labels.items()}
    repeatable = all(np.array_equal(labels["pcss"][0], other) for other in labels["pcss"][1:])
    log(f"whole cloud: {args.cloud_points:,} points ({runs['pcss'][0]['subsampled']:,} after pcss's 0.05 m grid, "
        f"{runs['open3d-ml'][0]['subsampled']:,} after Open3D-ML's), patches of "
        f"{args.points:,}, {args.inference_batch} per network call, {args.threads} torch thread(s), device "
        f"{runs['pcss'][0]['device']}; one untimed warm-up per process, median of {args.cloud_repeat} alternating runs")
    for who, done in runs.items():
        times = [r["seconds"] for r in done]
        log(f"  {who:9s}: median {med[who]:.1f} s (min {min(times):.1f}, max {max(times):.1f}) = "
            f"{args.cloud_points / med[who]:,.0f} points/s; {done[0]['patches']} patches; peak RSS "
            f"{max(r['peak_mb'] for r in done):,.0f} MB ({max(r['peak_mb'] - r['before_mb'] for r in done):,.0f} MB "
            f"over the process before its passes)")
    log(f"  Open3D-ML / pcss wall time: {ratio:.2f}x (target >= {CLOUD_SPEEDUP})")
    log(f"  same label: {100 * same:.2f} % of points (target >= {100 * CLOUD_AGREEMENT:.0f} %); two pcss passes "
        f"with sampler seeds 0 and 1: {100 * seeds_same:.2f} %; pcss's runs identical: {'yes' if repeatable else 'NO'}")
    log(f"  labels equal to the street's truth: pcss {100 * right['pcss']:.2f} %, Open3D-ML {100 * right['open3d-ml']:.2f} %")
    return 0 if ratio >= CLOUD_SPEEDUP and same >= CLOUD_AGREEMENT else 1


def cloud_child(spec: dict) -> None:
    """One contender's warm-up and timed pass, in this fresh process (``_cloud_run``)."""
    torch.set_num_threads(spec["threads"])
    state = torch.load(spec["weights"], weights_only=True)
    run, patches = (_pcss_pass if spec["who"] == "pcss" else _open3d_ml_pass)(spec, state)
    coloured = spec["coloured"]
    cloud = synthetic_street(spec["cloud_points"], seed=1, coloured=coloured)
    warm_up = synthetic_street(2 * spec["points"], seed=2, coloured=coloured)
    before = _status_mb("VmRSS")
    run(*warm_up)
    patches.clear()
    t0 = time.perf_counter()
    labels, subsampled = run(*cloud)
    seconds = time.perf_counter() - t0
    np.save(spec["labels"], labels.astype(np.int16))
    print(json.dumps({"seconds": seconds, "before_mb": before, "peak_mb": _status_mb("VmHWM"),
                      "patches": sum(patches), "subsampled": subsampled, "device": spec["device"]}), flush=True)


def _pcss_pass(spec: dict, state: dict):
    model = RandLANet(IN_CHANNELS, CLASSES)
    model.load_state_dict(from_open3d_ml(state, model))
    cfg = SamplingConfig(num_points=spec["points"], inference_batch=spec["batch"], workers=spec["threads"])
    patches: list[int] = []

    def run(xyz, rgb, truth):
        cloud = Cloud(xyz, rgb, truth, ["r", "g", "b"], [str(c) for c in range(CLASSES)])
        labels, info = predict_split(model, cloud, cfg, device=spec["device"], seed=spec["seed"])
        patches.append(info["passes"])
        return labels, info["subsampled_points"]

    return run, patches


def _open3d_ml_pass(spec: dict, state: dict):
    import logging
    import random

    from open3d.ml.torch.pipelines import SemanticSegmentation

    logging.getLogger().setLevel(logging.WARNING)
    model = open3d_ml_model(spec["points"])
    model.load_state_dict(state)
    pipeline = SemanticSegmentation(model, device=spec["device"], batch_size=spec["batch"],
                                    main_log_dir=str(Path(spec["tmp"]) / "open3d_ml_logs"))
    patches: list[int] = []
    update_probs = model.update_probs

    def counted(inputs, results, test_probs):          # one call per batch: count its patches
        patches.append(int(results.shape[0]))
        return update_probs(inputs, results, test_probs)

    model.update_probs = counted

    def run(xyz, rgb, truth):
        np.random.seed(spec["seed"]), random.seed(spec["seed"])      # its sampler's global generators
        result = pipeline.run_inference({"point": xyz, "feat": rgb, "label": truth.astype(np.int32)})
        return np.asarray(result["predict_labels"]), len(pipeline.test_probs[-1])   # its grid-subsampled points

    return run, patches


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--points", type=int, default=65536)
    p.add_argument("--batch", type=int, default=2)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--device", default="cpu", choices=("cpu", "cuda"))
    p.add_argument("--cloud-points", type=int, default=1_000_000)
    p.add_argument("--cloud-repeat", type=int, default=3)
    p.add_argument("--train-steps", type=int, default=40,
                   help="steps of pcss's training before the whole-cloud case (0: its seeded, untrained weights)")
    p.add_argument("--train-points", type=int, default=400_000)
    p.add_argument("--inference-batch", type=int, default=SamplingConfig().inference_batch)
    p.add_argument("--no-memory", action="store_true")
    p.add_argument("--no-cloud", action="store_true")
    p.add_argument("--cloud-only", action="store_true")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--memory-child", help=argparse.SUPPRESS)
    p.add_argument("--cloud-child", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.memory_child:
        memory_child(json.loads(args.memory_child))
        return 0
    if args.cloud_child:
        cloud_child(json.loads(args.cloud_child))
        return 0
    if args.quick:
        args.points, args.repeat, args.no_memory, args.cloud_points, args.cloud_repeat = 16384, 3, True, 200_000, 1
        args.train_steps, args.train_points = min(args.train_steps, 20), 200_000
    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    log(f"torch {torch.__version__}, {os.cpu_count()} CPUs, {args.threads} threads, device {device}, load "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}; batch {args.batch} x {args.points:,} points")
    status = 0
    if not args.cloud_only:
        batch, prep = sample_batch(args.points, args.batch)
        status = parity(args, batch, device) if device.type == "cpu" else 0
        throughput(args, batch, prep, device)
        if not args.no_memory:
            memory(args, device)
    if not args.no_cloud:
        torch.manual_seed(0)                                   # the seeded weights both contenders get
        status = max(status, whole_cloud(args, device))
    log(f"load at the end {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return status


if __name__ == "__main__":
    sys.exit(main())
