"""Superpoint Graph's superedges: the reference's Delaunay adjacency against the k-nearest-
neighbour graph, on the same partition (issue 26, section 2).

    .venv/bin/python benchmarks/superedge_adjacency.py [--reg 0.8] [--k 10]

Oakland part3_an (``$PCSS_SHARED_DATA/mls/oakland_part3_an.xyz_label_conf``), partitioned by
pcss with the default settings at ``--reg``; superedges (``pcss.points.superedges``) computed
on the voxel nodes, as the reference does, both ways. Prints per way the time, the point pairs
and the superedges, and how many superedges each way has that the other lacks. The SPG's mIoU
with each way (the issue's third figure) needs the network: not measured here yet.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from partition_speed import oakland  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reg", type=float, default=0.8)
    ap.add_argument("--k", type=int, default=10)
    args = ap.parse_args(argv)
    from pcss.points.cutpursuit import CutPursuitConfig
    from pcss.points.partition import PartitionConfig, partition_cloud
    from pcss.points.superedges import point_pairs, superedges

    xyz, _ = oakland()
    t = time.perf_counter()
    result = partition_cloud(xyz, PartitionConfig(cut_pursuit=CutPursuitConfig(reg_strength=args.reg)), threads=2)
    nodes, node_sp = result.voxels.xyz, result.partition.components
    print(f"Oakland part3_an: {len(xyz):,} points, {len(nodes):,} nodes, {result.partition.n_components} "
          f"superpoints at reg {args.reg} ({time.perf_counter() - t:.1f} s)")
    found = {}
    for way in ("delaunay", "knn"):
        t = time.perf_counter()
        graph = superedges(nodes, node_sp, adjacency=way, k=args.k)
        seconds = time.perf_counter() - t
        pairs = len(point_pairs(nodes, way, args.k)[0])
        found[way] = set(zip(graph.source.tolist(), graph.target.tolist()))
        print(f"  {way:8s}: {seconds:6.2f} s, {pairs:,} point pairs, {len(graph.source):,} superedges "
              f"(both directions)")
    only_d, only_k = found["delaunay"] - found["knn"], found["knn"] - found["delaunay"]
    print(f"  superedges only in delaunay: {len(only_d):,}; only in knn: {len(only_k):,}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
