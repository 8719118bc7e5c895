"""Superpoint Graph's partition at scale: a 10-million-point cloud partitioned tile by tile, as
the workflow does it, with each job's peak memory and the total time.

    .venv/bin/python benchmarks/partition_scale.py [--cloud uniform|autzen] [--points 10000000]
        [--jobs 2] [--part-points 500000] [--keep]

The cloud: ``uniform`` is the tiling benchmark's (``benchmarks/tiling_memory.py``: a synthetic
LAS, 10 points/m², uniform in x, y and z over 0-40 m, in random order: no structure, so its
partition is one superpoint per tile and it measures the pipeline's cost, not the cut
pursuit's); ``autzen`` is the shared Autzen sample in metres, copied side by side to
``--points`` (real structure: buildings, trees, ground). Either is tiled into 50 m tiles with a
3 m buffer. The tiles are grouped into jobs of at least ``--part-points`` points
(``pcss.io.tiles.tile_parts``, as the feature jobs are) and each job runs in a fresh
interpreter, ``--jobs`` at a time on one thread each (Snakemake on 2 cores):
``pcss.points.partition.write_superpoint_part`` with the default settings (voxel 0.05 m, 45 and
10 neighbours, reg_strength 0.8). A job holds one tile at a time.

Bars: every job's peak resident memory (``os.wait4``) under 2048 MB, and the partition of the
whole cloud under 10 minutes on 2 cores. Exit status 1 if either is missed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from tiling_memory import TILE_CHILD, measure, write_las  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
BAR_MB = 2048
BAR_SECONDS = 600

JOB_CHILD = """
import json, sys, time
from pcss.io import canonical
from pcss.points.partition import write_superpoint_part
files, out = sys.argv[1].split(","), sys.argv[2]
start = time.perf_counter()
counts = []
write_superpoint_part(files, out, threads=1,
                      on_table=lambda path, table: counts.append(canonical.metadata(table)["superpoints"]))
print(json.dumps({"superpoints": sum(counts), "seconds": time.perf_counter() - start}))
"""


def run_jobs(parts: list[list[Path]], out: Path, jobs: int) -> list[dict]:
    """Each part in a fresh interpreter, ``jobs`` at a time; per job its peak RSS and result."""
    env = {**os.environ, "PYTHONPATH": str(REPO / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    pending = list(enumerate(parts))
    running: dict[int, tuple[int, subprocess.Popen, object, float]] = {}
    done = []
    while pending or running:
        while pending and len(running) < jobs:
            i, files = pending.pop(0)
            log = tempfile.TemporaryFile("w+")
            proc = subprocess.Popen([sys.executable, "-c", JOB_CHILD, ",".join(map(str, files)),
                                     str(out / f"part{i}")], stdout=log, env=env)
            running[proc.pid] = (i, proc, log, time.perf_counter())
        pid, status, usage = os.wait4(-1, 0)
        if pid not in running:
            continue
        i, proc, log, start = running.pop(pid)
        if os.waitstatus_to_exitcode(status) != 0:
            raise SystemExit(f"job {i} failed with status {os.waitstatus_to_exitcode(status)}")
        log.seek(0)
        result = json.loads(log.read().strip().splitlines()[-1])
        log.close()
        done.append({"part": i, "tiles": len(parts[i]), "peak_mb": usage.ru_maxrss / 1024.0,
                     "seconds": time.perf_counter() - start, **result})
        print(f"  job {i:3d}: {len(parts[i]):3d} tiles, {result['superpoints']:7,} superpoints, "
              f"{done[-1]['seconds']:6.1f} s, peak {done[-1]['peak_mb']:6.0f} MB "
              f"({len(done)} of {len(parts)} done)", flush=True)
    return done


def write_autzen(path: Path, points: int) -> None:
    """The Autzen sample in metres (``$PCSS_SHARED_DATA/als/autzen_class.las``), copied side by
    side (10 m apart) until about ``points`` points, as a LAS in metres."""
    import laspy
    import numpy as np

    root = Path(os.environ.get("PCSS_SHARED_DATA", REPO.parent / "shared" / "data"))
    las = laspy.read(root / "als" / "autzen_class.las")
    feet = 0.3048006096012192
    xyz = np.column_stack([las.x, las.y, las.z]) * feet
    xyz -= xyz.min(axis=0)
    copies = max(1, round(points / len(xyz)))
    side = int(np.ceil(np.sqrt(copies)))
    ext = xyz.max(axis=0) + 10.0
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = np.array([0.001, 0.001, 0.001])
    header.offsets = np.array([500_000.0, 4_500_000.0, 0.0])
    with laspy.open(path, mode="w", header=header) as writer:
        for i in range(copies):
            record = laspy.ScaleAwarePointRecord.zeros(len(xyz), header=header)
            record.x = header.offsets[0] + xyz[:, 0] + ext[0] * (i % side)
            record.y = header.offsets[1] + xyz[:, 1] + ext[1] * (i // side)
            record.z = xyz[:, 2]
            record.classification = np.asarray(las.classification)
            writer.write_points(record)


def run(work: Path, args) -> int:
    from pcss.io.tiles import tile_parts

    las = work / f"{args.cloud}.las"
    t = time.perf_counter()
    (write_las if args.cloud == "uniform" else write_autzen)(las, args.points)
    print(f"wrote {args.cloud} cloud of {args.points:,} points in {time.perf_counter() - t:.1f} s")
    tile_mb, tile_s, summary = measure(TILE_CHILD, str(las), str(work / "tiles"), "1000000")
    print(f"tiled into {summary['tiles']} tiles in {tile_s:.1f} s (peak {tile_mb:.0f} MB)")
    parts = [[work / "tiles" / f"{t}.parquet" for t in part] for part in tile_parts(work / "tiles", args.part_points)]
    print(f"{len(parts)} partition jobs of at least {args.part_points:,} points, {args.jobs} at a time, 1 thread each")
    t = time.perf_counter()
    done = run_jobs(parts, work / "superpoints", args.jobs)
    seconds = time.perf_counter() - t
    peak = max(d["peak_mb"] for d in done)
    total = sum(d["superpoints"] for d in done)
    print(f"partition: {args.points:,} points, {total:,} superpoints in {seconds:.1f} s "
          f"({args.points / seconds / 1e6:.3f} M points/s); largest job peak {peak:.0f} MB")
    print(f"  peak / {BAR_MB} MB bar: {peak / BAR_MB:.2f}; time / {BAR_SECONDS} s bar: {seconds / BAR_SECONDS:.2f}"
          f" (with tiling: {(seconds + tile_s) / BAR_SECONDS:.2f})")
    ok = peak < BAR_MB and seconds < BAR_SECONDS
    print("OK: under both bars" if ok else "MISSED: a bar is exceeded")
    return 0 if ok else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cloud", choices=("uniform", "autzen"), default="uniform")
    ap.add_argument("--points", type=int, default=10_000_000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--part-points", type=int, default=500_000)
    ap.add_argument("--keep", action="store_true", help="work in benchmarks/out/partition_scale and keep it")
    args = ap.parse_args(argv)
    if args.keep:
        work = REPO / "benchmarks" / "out" / f"partition_scale_{args.cloud}"
        work.mkdir(parents=True, exist_ok=True)
        return run(work, args)
    with tempfile.TemporaryDirectory(prefix="pcss-partition-scale-") as tmp:
        return run(Path(tmp), args)


if __name__ == "__main__":
    sys.exit(main())
