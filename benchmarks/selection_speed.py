"""Speed of the four feature scorers on 1 million points x 9 features, on 2 cores.

    .venv/bin/python benchmarks/selection_speed.py [--points 1000000] [--cores 2]
                                                   [--config src/pcss/data/subsets/toronto3d.yaml]
                                                   [--end-to-end] [--repeat 3]

The bar: IG, Chi², ReliefF and RF importance together finish in under 60 s with the scorer
settings of the thesis configs (src/pcss/data/subsets/toronto3d.yaml: MDL with 1024 candidate cuts,
ReliefF m = 2000 and k = 10, a 50-tree forest on 100,000 points), the process pinned to
`--cores` CPUs and every thread pool sized to match. Prints the time of each scorer, the
total, and the ratio total / 60 s; exit status 1 when the bar is missed.

``--end-to-end`` also writes the table (with its ``class`` column) to Parquet and runs the real
``pcss rank TABLE --label class --method ig,chi2,relieff,rf --config CONFIG --jobs CORES
--seed 42`` in a subprocess (pinned like this process, the same settings), alternating with the
in-process scorers, the median of ``--repeat`` runs each, and prints end to end / in process
(target: within 1.3x).

The table mimics a feature table: float32, 8 classes with unequal frequencies, 5 features
that depend on the class in different ways and 4 that are noise, 1% of rows undefined (NaN).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

BAR_S = 60.0
END_TO_END_BAR = 1.3


def pin(cores: int) -> list[int]:
    """Pin this process to `cores` CPUs and size the BLAS/OpenMP pools before numpy loads."""
    available = sorted(os.sched_getaffinity(0))
    chosen = available[:cores]
    os.sched_setaffinity(0, chosen)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[var] = str(len(chosen))
    return chosen


def synthetic_table(points: int, seed: int = 0):
    import numpy as np
    import pyarrow as pa

    rng = np.random.default_rng(seed)
    weights = np.array([30, 20, 15, 12, 10, 7, 4, 2], float)
    y = rng.choice(len(weights), points, p=weights / weights.sum())
    cols = {
        "height_difference_k100": np.abs(0.3 * y + rng.normal(0, 0.3, points)),
        "planarity_k100": np.clip(0.8 - 0.1 * y + rng.normal(0, 0.15, points), 0, 1),
        "verticality_k100": np.clip((y % 3) * 0.3 + rng.normal(0, 0.2, points), 0, 1),
        "sphericity_k100": rng.beta(2 + (y == 2), 5, points),
        "omnivariance_k100": np.exp(rng.normal(-3 + 0.2 * (y > 4), 0.5, points)),
        "linearity_k100": rng.random(points),
        "anisotropy_k100": rng.random(points),
        "eigenentropy_k100": rng.normal(0, 1, points),
        "surface_variation_k100": rng.exponential(0.05, points),
    }
    table = {k: v.astype(np.float32) for k, v in cols.items()}
    undefined = rng.random(points) < 0.01
    for v in table.values():
        v[undefined] = np.nan
    return pa.table(table), y


def in_process(table, y, config, threads: dict, verbose: bool) -> float:
    """Seconds the four scorers take on the table, called directly."""
    from pcss.selection import SCORERS

    total = 0.0
    for method in ("ig", "chi2", "relieff", "rf"):
        settings = {**config.scorers.get(method, {}), **threads.get(method, {})}
        start = time.perf_counter()
        result = SCORERS[method](table, y, **settings)
        elapsed = time.perf_counter() - start
        total += elapsed
        if verbose:
            best = ", ".join(n.removesuffix("_k100") for n, _ in result.ranked()[:3])
            print(f"  {method:8s} {elapsed:7.2f} s   ({result.points:,} points, {result.undefined:,} "
                  f"undefined; top: {best})")
    return total


def end_to_end(table, y, config_name: str, cores: int, repeat: int, inproc) -> float:
    """Median seconds of ``pcss rank`` in a subprocess against the median of ``inproc()``,
    alternating; prints both and the ratio."""
    import statistics
    import subprocess
    import tempfile
    from pathlib import Path

    import pyarrow as pa
    import pyarrow.parquet as pq

    script = Path(sys.executable).parent / "pcss"
    pcss = [str(script)] if script.is_file() else [sys.executable, "-m", "pcss.cli"]
    walls, inside = [], []
    with tempfile.TemporaryDirectory(prefix="pcss-rank-") as tmp:
        path = Path(tmp) / "features.parquet"
        pq.write_table(table.append_column("class", pa.array(y)), path)
        cmd = [*pcss, "rank", str(path), "--label", "class", "--method", "ig,chi2,relieff,rf",
               "--config", config_name, "--jobs", str(cores), "--seed", "42",
               "--out", str(Path(tmp) / "scores.json")]
        for i in range(repeat):
            start = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True)
            walls.append(time.perf_counter() - start)
            if proc.returncode != 0:
                raise RuntimeError(f"pcss rank failed ({proc.returncode}): {proc.stderr[-2000:]}")
            inside.append(inproc())
            print(f"  run {i + 1}: pcss rank {walls[-1]:.2f} s, in process {inside[-1]:.2f} s", flush=True)
    wall, ref = statistics.median(walls), statistics.median(inside)
    ratio = wall / ref
    print(f"end to end: pcss rank {wall:.2f} s vs in process {ref:.2f} s (medians of {repeat}): "
          f"ratio {ratio:.2f} (target <= {END_TO_END_BAR}) -> {'ok' if ratio <= END_TO_END_BAR else 'MISSED'}")
    return ratio


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--config", default="toronto3d", help="subsets config whose scorer settings to use")
    parser.add_argument("--end-to-end", action="store_true", help="also time `pcss rank` in a subprocess")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each for --end-to-end (median)")
    args = parser.parse_args()
    cpus = pin(args.cores)

    from pcss.selection import load_subsets_config

    config = load_subsets_config(args.config)
    table, y = synthetic_table(args.points)
    threads = {"relieff": {"workers": len(cpus)}, "rf": {"jobs": len(cpus)}}
    print(f"{args.points:,} points x {table.num_columns} features, {len(set(y.tolist()))} classes, "
          f"CPUs {cpus}, settings from {config.source}")
    total = in_process(table, y, config, threads, verbose=True)
    ratio = total / BAR_S
    verdict = "ok" if total < BAR_S else "MISSED"
    print(f"total {total:.2f} s vs {BAR_S:.0f} s reference: ratio {ratio:.2f} -> {verdict}")
    ok = total < BAR_S
    if args.end_to_end:
        e2e = end_to_end(table, y, args.config, len(cpus), max(1, args.repeat),
                         lambda: in_process(table, y, config, threads, verbose=False))
        ok = ok and e2e <= END_TO_END_BAR
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
