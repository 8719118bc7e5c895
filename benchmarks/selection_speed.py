"""Speed of the four feature scorers on 1 million points x 9 features, on 2 cores.

    .venv/bin/python benchmarks/selection_speed.py [--points 1000000] [--cores 2]
                                                   [--config src/pcss/data/subsets/toronto3d.yaml]

The bar: IG, Chi², ReliefF and RF importance together finish in under 60 s with the scorer
settings of the thesis configs (src/pcss/data/subsets/toronto3d.yaml: MDL with 1024 candidate cuts,
ReliefF m = 2000 and k = 10, a 50-tree forest on 100,000 points), the process pinned to
`--cores` CPUs and every thread pool sized to match. Prints the time of each scorer, the
total, and the ratio total / 60 s; exit status 1 when the bar is missed.

The table mimics a feature table: float32, 8 classes with unequal frequencies, 5 features
that depend on the class in different ways and 4 that are noise, 1% of rows undefined (NaN).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

BAR_S = 60.0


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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--config", default="toronto3d", help="subsets config whose scorer settings to use")
    args = parser.parse_args()
    cpus = pin(args.cores)

    from pcss.selection import SCORERS, load_subsets_config

    config = load_subsets_config(args.config)
    table, y = synthetic_table(args.points)
    threads = {"relieff": {"workers": len(cpus)}, "rf": {"jobs": len(cpus)}}
    print(f"{args.points:,} points x {table.num_columns} features, {len(set(y.tolist()))} classes, "
          f"CPUs {cpus}, settings from {config.source}")
    total = 0.0
    for method in ("ig", "chi2", "relieff", "rf"):
        settings = {**config.scorers.get(method, {}), **threads.get(method, {})}
        start = time.perf_counter()
        result = SCORERS[method](table, y, **settings)
        elapsed = time.perf_counter() - start
        total += elapsed
        best = ", ".join(n.removesuffix("_k100") for n, _ in result.ranked()[:3])
        print(f"  {method:8s} {elapsed:7.2f} s   ({result.points:,} points, {result.undefined:,} undefined; "
              f"top: {best})")
    ratio = total / BAR_S
    verdict = "ok" if total < BAR_S else "MISSED"
    print(f"total {total:.2f} s vs {BAR_S:.0f} s reference: ratio {ratio:.2f} -> {verdict}")
    return 0 if total < BAR_S else 1


if __name__ == "__main__":
    sys.exit(main())
