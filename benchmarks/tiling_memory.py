"""Peak memory of streaming tiling, against reading the whole LAS at once.

    .venv/bin/python benchmarks/tiling_memory.py [--points 10000000] [--keep]

Writes a synthetic LAS (point format 3, written chunk by chunk so this process stays small),
then runs two fresh subprocesses on it and takes each one's peak resident memory:

- tiling: ``pcss.io.iter_chunks(path, chunk_points=1_000_000)`` -> ``tile_stream`` (50 m tiles,
  3 m buffer);
- reference: ``laspy.read(path)`` (the whole file in memory).

The bar: tiling peaks under 2048 MB. Exit status 1 when it is missed.

Each child's peak comes from ``os.wait4``, the per-child form of
``getrusage(RUSAGE_CHILDREN).ru_maxrss``: the latter is the maximum over every child waited
for, so with two children it could not tell the smaller one's peak. It is printed as a
cross-check (it must equal the larger of the two).

Points are uniform over a square at 10 points/m² (25,000 core points per 50 m tile) and in
random order, the worst case for the spill: every flush touches every tile. Real LAS files are
in flight-line order and spill less.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BAR_MB = 2048
DENSITY = 10.0  # points per m²
REPO = Path(__file__).resolve().parents[1]

TILE_CHILD = """
import json, sys
from pcss.io import iter_chunks
from pcss.datasets.tiling import tile_stream
path, out, chunk = sys.argv[1], sys.argv[2], int(sys.argv[3])
m = tile_stream(iter_chunks(path, chunk_points=chunk), out, 50.0, 3.0)
tiles = m["tiles"]
print(json.dumps({"points": m["points"], "core": sum(t["core_points"] for t in tiles),
                  "tiles": len(tiles), "largest_tile": max(t["points"] for t in tiles),
                  "spill": m["spill"]}))
"""

READ_CHILD = """
import json, sys, laspy
las = laspy.read(sys.argv[1])
print(json.dumps({"points": len(las.points)}))
"""


def write_las(path: Path, points: int, chunk: int = 1_000_000, seed: int = 0) -> float:
    """A synthetic format-3 LAS over a square of side sqrt(points / DENSITY); returns the side."""
    import laspy

    side = float(np.sqrt(points / DENSITY))
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = np.array([0.001, 0.001, 0.001])
    header.offsets = np.array([500_000.0, 4_500_000.0, 0.0])  # UTM-like magnitudes
    rng = np.random.default_rng(seed)
    with laspy.open(path, mode="w", header=header) as writer:
        for start in range(0, points, chunk):
            writer.write_points(_record(header, min(chunk, points - start), side, rng))
    return side


def _record(header, n: int, side: float, rng: np.random.Generator):
    import laspy

    record = laspy.ScaleAwarePointRecord.zeros(n, header=header)
    record.x = header.offsets[0] + rng.uniform(0.0, side, n)
    record.y = header.offsets[1] + rng.uniform(0.0, side, n)
    record.z = rng.uniform(0.0, 40.0, n)
    record.intensity = rng.integers(0, 65535, n, dtype=np.uint16)
    record.return_number = np.ones(n, dtype=np.uint8)
    record.number_of_returns = np.ones(n, dtype=np.uint8)
    record.classification = rng.integers(1, 10, n, dtype=np.uint8)
    record.gps_time = np.sort(rng.uniform(0.0, 1e5, n))
    for band in ("red", "green", "blue"):
        record[band] = rng.integers(0, 65535, n, dtype=np.uint16)
    return record


def measure(code: str, *args: str) -> tuple[float, float, dict]:
    """Run `code` in a fresh interpreter; return (peak RSS in MB, seconds, its JSON output)."""
    env = {**os.environ, "PYTHONPATH": str(REPO / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}
    with tempfile.TemporaryFile("w+") as out:
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=out, env=env)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        seconds = time.perf_counter() - start
        out.seek(0)
        text = out.read()
    if proc.returncode != 0:
        raise SystemExit(f"child failed with status {proc.returncode}")
    return usage.ru_maxrss / 1024.0, seconds, json.loads(text.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=10_000_000)
    parser.add_argument("--chunk-points", type=int, default=1_000_000)
    parser.add_argument("--keep", action="store_true", help="work in benchmarks/out/ and keep the files")
    args = parser.parse_args(argv)
    if args.keep:
        work = REPO / "benchmarks" / "out" / "tiling_memory"
        work.mkdir(parents=True, exist_ok=True)
        return run(work, args)
    with tempfile.TemporaryDirectory(prefix="pcss-tiling-bench-") as tmp:
        return run(Path(tmp), args)


def run(work: Path, args: argparse.Namespace) -> int:
    las = work / "synthetic.las"
    start = time.perf_counter()
    side = write_las(las, args.points)
    print(f"wrote {args.points:,} points ({las.stat().st_size / 2**20:.0f} MB LAS, {side:.0f} m square) "
          f"in {time.perf_counter() - start:.1f} s")
    tile_mb, tile_s, summary = measure(TILE_CHILD, str(las), str(work / "tiles"), str(args.chunk_points))
    read_mb, read_s, read_info = measure(READ_CHILD, str(las))
    children_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    if not summary["points"] == summary["core"] == read_info["points"] == args.points:
        raise SystemExit(f"point counts disagree: {summary}, read {read_info}")
    print(f"tiles: {summary['tiles']} (largest {summary['largest_tile']:,} rows with buffer), "
          f"spill: {summary['spill']}")
    print(f"tiling peak RSS:     {tile_mb:8.0f} MB  ({tile_s:.1f} s)")
    print(f"whole-read peak RSS: {read_mb:8.0f} MB  ({read_s:.1f} s)")
    print(f"RUSAGE_CHILDREN max: {children_mb:8.0f} MB  (cross-check: max of the two)")
    print(f"tiling / {BAR_MB} MB bar: {tile_mb / BAR_MB:.2f}")
    print(f"tiling / whole read: {tile_mb / read_mb:.2f}")
    if tile_mb >= BAR_MB:
        print(f"FAIL: tiling peaked at {tile_mb:.0f} MB, over the {BAR_MB} MB bar")
        return 1
    print("OK: under the bar")
    return 0


if __name__ == "__main__":
    sys.exit(main())
