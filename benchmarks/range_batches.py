"""Does preparing a batch bound the training of the Chapter 3 networks? Measured in one run.

    .venv/bin/python benchmarks/range_batches.py [--quick] [--threads 2] [--device auto|cpu|cuda]
        [--frame PATH.bin] [--network segunet3d] [--workers 0]

A real frame (default: the shared SemanticKITTI sample, ``$PCSS_SHARED_DATA``; else a synthetic
64-beam frame) goes through the stage's own steps once: its feature table (m50-d0.5, the
thesis's segment size), then one saved range frame per width (64 x 512 / 1024 / 2048, as the
``range_images`` job writes them). Then, per width at the thesis's batch size (16 / 8 / 4):

- **prepare**: what the training loop's data loader does for one batch: load the batch's frames
  from disk, pick the 10 bands, augment (flip, rotate), normalise, add the mask band, stack
  (``pcss.range.data.RangeImages`` + torch's default collate), single-threaded;
- **step**: one training step of the network as published (base 64) at that batch: forward,
  weighted cross-entropy, backward, SGD with momentum (CUDA: under autocast), median of repeats
  after a warm-up.

Printed: both times and **prepare / step** (target < 10 %). With ``--workers N`` the data loader
prepares N batches at once while the device trains, so the cost that can hold training back is
prepare / N; the ratio is printed for the given N (0 = in the training process, the fraction
as it is). On CPU a step at base 64 takes tens of seconds, so the fraction is small; on a GPU
the step is milliseconds and the workers matter (run it there: ``--device cuda``).
``--quick``: W = 512 only, one timed step. Exit status 1 if the target is missed.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
import torch  # noqa: E402

from pcss.datasets.convert import apply_class_map  # noqa: E402
from pcss.datasets.registry import load_dataset  # noqa: E402
from pcss.features.tiles import tile_feature_table  # noqa: E402
from pcss.io.canonical import update_metadata  # noqa: E402
from pcss.io.kitti import read_kitti  # noqa: E402
from pcss.range.bands import BAND_SETS, BANDS  # noqa: E402
from pcss.range.data import RangeImages  # noqa: E402
from pcss.range.frames import make_frame, save_frame  # noqa: E402
from pcss.range.networks import build_network  # noqa: E402
from pcss.range.projection import SphericalProjection  # noqa: E402
from pcss.train import WeightedCrossEntropy, pick_device  # noqa: E402

THESIS_BATCH = {512: 16, 1024: 8, 2048: 4}
SPEC = "m50-d0.5"
TARGET = 0.10


def frame_table(path: Path | None) -> tuple[pa.Table, int, str]:
    """The frame as a tile (class column, frame metadata), its class count and its origin."""
    if path is None:
        shared = Path(os.environ.get("PCSS_SHARED_DATA", REPO.parent / "shared" / "data"))
        path = shared / "scans/semantickitti/00/velodyne/000000.bin"
    entry = load_dataset("semantickitti_sample")
    if path.is_file():
        table = read_kitti(path)
        cmap = entry.class_map()
        classes = apply_class_map(table.column("label").to_numpy(), cmap)
        origin = str(path)
    else:
        from pcss.datasets.synthetic import FramesConfig, MlsConfig, generate_frames

        out = Path(tempfile.mkdtemp())
        generate_frames(FramesConfig(n_frames=1, sequences=("00",)), 0, out, street=MlsConfig(length=40.0))
        table = read_kitti(next(out.rglob("*.bin")))
        classes = np.clip(table.column("label").to_numpy() - 1, -1, None)
        cmap = load_dataset("synthetic_frames").class_map()
        origin = "a synthetic frame (no shared sample)"
    table = update_metadata(table.append_column("class", pa.array(classes.astype(np.int32))),
                            tile={"id": "bench", "mode": "frames"}, class_names=list(cmap.names), ignore_class=-1)
    return table, len(cmap.names), origin


def prepare_seconds(paths: list[Path], batch: int, repeat: int) -> float:
    data = RangeImages(paths, list(BAND_SETS["features"]), None, {"flip": True, "rotate": True}, seed=0)
    times = []
    for r in range(repeat):
        data.set_epoch(r)
        start = time.perf_counter()
        torch.utils.data.default_collate([data[i % len(paths)] for i in range(batch)])
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def step_seconds(network: str, n_classes: int, width: int, batch: int, device: torch.device, repeat: int) -> float:
    torch.manual_seed(0)
    model = build_network(network, len(BAND_SETS["features"]) + 1, n_classes).to(device)
    opt = torch.optim.SGD(model.parameters(), lr=0.001, momentum=0.9)
    loss_fn = WeightedCrossEntropy(torch.ones(n_classes, device=device))
    x = torch.randn(batch, len(BAND_SETS["features"]) + 1, 64, width, device=device)
    y = torch.randint(0, n_classes, (batch, 64, width), device=device)
    amp = torch.autocast("cuda", dtype=torch.bfloat16) if device.type == "cuda" else torch.autocast("cpu", enabled=False)
    times = []
    for r in range(repeat + 1):             # the first is a warm-up
        if device.type == "cuda":
            torch.cuda.synchronize()
        start = time.perf_counter()
        opt.zero_grad(set_to_none=True)
        with amp:
            loss = loss_fn(model(x).float(), y)
        loss.backward()
        opt.step()
        if device.type == "cuda":
            torch.cuda.synchronize()
        times.append(time.perf_counter() - start)
    return statistics.median(times[1:])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--frame", type=Path)
    ap.add_argument("--network", default="segunet3d")
    ap.add_argument("--workers", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    device = pick_device(args.device)
    table, n_classes, origin = frame_table(args.frame)
    start = time.perf_counter()
    features = tile_feature_table(table, SPEC, None, threads=args.threads)
    print(f"frame: {origin}, {table.num_rows} points; feature table {SPEC} in {time.perf_counter() - start:.1f} s")
    print(f"device {device}, {args.threads} CPU threads, network {args.network} at base 64, "
          f"data-loader workers {args.workers}")
    widths = (512,) if args.quick else (512, 1024, 2048)
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for width in widths:
            frame = make_frame(table, features, SphericalProjection(64, width, 3.0, -25.0), SPEC, BANDS)
            paths = []
            for i in range(4):           # a few files, so that the page cache holds what a disk would
                paths.append(Path(tmp) / f"w{width}_{i}.npz")
                save_frame(paths[-1], frame)
            batch = THESIS_BATCH[width]
            prep = prepare_seconds(paths, batch, 3 if args.quick else 5)
            step = step_seconds(args.network, n_classes, width, batch, device, 1 if args.quick else 3)
            share = prep / max(args.workers, 1) / step
            ok &= share < TARGET
            print(f"64x{width:<5} batch {batch:>2}: prepare {prep * 1000:7.0f} ms ({prep / batch * 1000:.0f} ms a frame), "
                  f"step {step * 1000:8.0f} ms -> prepare/step {share:6.1%} (target < {TARGET:.0%})"
                  + ("" if share < TARGET else "  MISSED"))
    print("target met" if ok else "target missed")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
