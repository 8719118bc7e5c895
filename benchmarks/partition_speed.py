"""Superpoint Graph's partition: pcss's ℓ0 cut pursuit against pycut-pursuit 0.1.4, the same
graph, features, weights and regularisation strength given to both, measured in one run.

    .venv/bin/python benchmarks/partition_speed.py [--threads 2] [--repeat 3]
        [--only oakland,autzen] [--regs 0.08,0.8,8] [--voxel 0.05]

The graph is pcss's (``pcss.points.partition``, as Superpoint Graph builds it): voxel grid, the
four geometric features from 45 neighbours (verticality x2), the 10-nearest-neighbour graph with
weights 1 / (1 + d / mean d), mutual neighbours' weights summed (the reference's energy counts
both directed edges). pycut-pursuit minimises Σ‖y − x‖² + Σ w'[x_u ≠ x_v]; it is given
w' = λ w, so its minimiser is that of pcss's ½Σ‖y − x‖² + ½λΣ w[x_u ≠ x_v]. Both sides'
partitions are scored by pcss's ``energy`` (each component at its mean).

Reference: pycut-pursuit 0.1.4 (``cp_d0_dist``, the library of Superpoint Transformer; GPL-3,
not a dependency of pcss) runs in a subprocess from a venv of its own with numpy < 2, which this
script creates on first use (``$PCSS_PYCUT_VENV``, default ``~/.cache/pcss/pycut-venv``; pip
needs the package index). Its settings: the package's defaults (K 2, 2 split iterations, 3
k-means++ initialisations of 3 iterations, relative tolerance 1e-3, at most 10 iterations).
Its component ids are uint16: a result of more than 65,535 components is flagged.

Cases: Oakland part3_an (``$PCSS_SHARED_DATA/mls/oakland_part3_an.xyz_label_conf``, 100,000
points, the full ontology) and Autzen x9 (990,000 points in metres, ASPRS classes), each at
the ``--regs`` strengths (default 10x, 1x and 0.1x the outdoor default 0.8). Per case: the
energy, the number of components, the time of each side (one untimed warm-up, then the
median of ``--repeat`` runs, each side on ``--threads`` threads) and the oracle OA (every point
labelled with its superpoint's majority class). Targets per case: pcss's energy <= 1.01 x the
reference's, time <= 1.5 x, oracle OA >= the reference's - 0.5 points. Exit status 1 if any
is missed.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
FEET = 0.3048006096012192
VENV = Path(os.environ.get("PCSS_PYCUT_VENV", Path.home() / ".cache" / "pcss" / "pycut-venv"))
REFERENCE = "pycut-pursuit==0.1.4"

CHILD = r'''
import sys, time
import numpy as np
from pycut_pursuit.cp_d0_dist import cp_d0_dist
d = np.load(sys.argv[1])
y, first, adj, w = d["y"], d["first"], d["adj"], d["w"]
threads, repeat = int(d["threads"]), int(d["repeat"])
Y = np.asfortranarray(y.T)
times = []
for i in range(repeat + 1):                       # run 0: the warm-up
    t = time.perf_counter()
    comp, rx = cp_d0_dist(y.shape[1], Y, first, adj, edge_weights=w, verbose=False,
                          max_num_threads=threads)
    times.append(time.perf_counter() - t)
np.savez(sys.argv[2], comp=comp.astype(np.int64), n=np.int64(rx.shape[1]), times=np.array(times[1:]))
'''


def shared() -> Path:
    return Path(os.environ.get("PCSS_SHARED_DATA", REPO.parent / "shared" / "data"))


def reference_python() -> Path:
    """The reference's interpreter, its venv created on first use."""
    python = VENV / "bin" / "python"
    probe = [str(python), "-c", "import pycut_pursuit.cp_d0_dist"]
    if python.exists() and subprocess.run(probe, capture_output=True).returncode == 0:
        return python
    print(f"creating the reference's venv {VENV} ({REFERENCE}, numpy<2) ...", flush=True)
    VENV.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    subprocess.run([str(python), "-m", "pip", "install", "-q", "numpy<2", REFERENCE], check=True)
    subprocess.run(probe, check=True)
    return python


def oakland():
    from pcss.io.ascii import read_oakland
    table = read_oakland(shared() / "mls" / "oakland_part3_an.xyz_label_conf")
    xyz = np.column_stack([table.column(c).to_numpy() for c in "xyz"]).astype(np.float64)
    return xyz, table.column("label").to_numpy().astype(np.int64)


def autzen(copies: int = 9):
    import laspy
    las = laspy.read(shared() / "als" / "autzen_class.las")
    xyz = np.column_stack([las.x, las.y, las.z]) * FEET
    labels = np.asarray(las.classification, np.int64)
    side = int(np.ceil(np.sqrt(copies)))
    ext = xyz.max(0) - xyz.min(0) + 10.0
    tiles = [xyz + [ext[0] * (i % side), ext[1] * (i // side), 0.0] for i in range(copies)]
    return np.ascontiguousarray(np.concatenate(tiles)), np.tile(labels, copies)


def oracle_oa(superpoint: np.ndarray, labels: np.ndarray) -> float:
    """Share of points whose class is their superpoint's majority class."""
    _, label_id = np.unique(labels, return_inverse=True)
    pair, counts = np.unique(superpoint * (label_id.max() + 1) + label_id, return_counts=True)
    best = np.zeros(superpoint.max() + 1, np.int64)
    np.maximum.at(best, pair // (label_id.max() + 1), counts)
    return float(best.sum() / len(labels))


def forward_star(u, v, n):
    """pycut-pursuit's graph: edges sorted by first end, the first edge of each node."""
    order = np.argsort(u, kind="stable")
    first = np.searchsorted(u[order], np.arange(n + 1)).astype(np.uint32)
    return first, v[order].astype(np.uint32), order


def run_pcss(graph, reg, threads, repeat):
    import numba

    from pcss.points.cutpursuit import CutPursuitConfig, cut_pursuit
    numba.set_num_threads(threads)
    config = CutPursuitConfig(reg_strength=reg)
    times, part = [], None
    for i in range(repeat + 1):
        t = time.perf_counter()
        part = cut_pursuit(graph.features, graph.u, graph.v, graph.w, config)
        if i:
            times.append(time.perf_counter() - t)
    return part.components, float(np.median(times))


def run_reference(python, graph, reg, threads, repeat):
    n = len(graph.features)
    first, adj, order = forward_star(graph.u, graph.v, n)
    with tempfile.TemporaryDirectory() as tmp:
        given, got = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(given, y=graph.features.astype(np.float64), first=first, adj=adj,
                 w=(reg * graph.w[order]).astype(np.float64), threads=threads, repeat=repeat)
        subprocess.run([str(python), "-c", CHILD, str(given), str(got)], check=True)
        out = np.load(got)
        return out["comp"], int(out["n"]), float(np.median(out["times"]))


def case(name, xyz, labels, args, python, results):
    from pcss.points.cutpursuit import energy
    from pcss.points.partition import PartitionConfig, partition_graph, voxelise

    t = time.perf_counter()
    voxels = voxelise(xyz, args.voxel)
    graph = partition_graph(voxels.xyz, PartitionConfig(voxel=args.voxel), threads=args.threads)
    print(f"{name}: {len(xyz):,} points, {len(voxels.xyz):,} nodes (voxel {args.voxel} m), "
          f"{len(graph.u):,} edges; features and graph {time.perf_counter() - t:.2f} s", flush=True)
    print(f"  {'reg':>6} | {'side':9} | {'energy':>12} | {'components':>10} | {'time s':>7} | oracle OA")
    for reg in args.regs:
        ours, t_ours = run_pcss(graph, reg, args.threads, args.repeat)
        theirs, n_theirs, t_theirs = run_reference(python, graph, reg, args.threads, args.repeat)
        row = {}
        for side, comp, seconds in (("pcss", ours, t_ours), ("reference", theirs, t_theirs)):
            e = energy(graph.features, graph.u, graph.v, graph.w, comp, reg)[0]
            oa = oracle_oa(comp[voxels.of_point], labels)
            row[side] = (e, int(comp.max()) + 1, seconds, oa)
            flag = "  (uint16 ids: more than 65,535 components)" if side == "reference" and n_theirs > 65535 else ""
            print(f"  {reg:6g} | {side:9} | {e:12.2f} | {row[side][1]:10,} | {seconds:7.2f} | "
                  f"{100 * oa:6.2f} %{flag}", flush=True)
        (e1, _, s1, oa1), (e0, _, s0, oa0) = row["pcss"], row["reference"]
        checks = [(f"{name} reg {reg:g} energy pcss/reference", e1 / e0, "<= 1.01", e1 <= 1.01 * e0),
                  (f"{name} reg {reg:g} time pcss/reference", s1 / s0, "<= 1.5", s1 <= 1.5 * s0),
                  (f"{name} reg {reg:g} oracle OA pcss - reference (points)", 100 * (oa1 - oa0), ">= -0.5",
                   oa1 >= oa0 - 0.005)]
        results.extend(checks)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", default="oakland,autzen")
    ap.add_argument("--regs", default="8,0.8,0.08", type=lambda s: [float(x) for x in s.split(",")])
    ap.add_argument("--voxel", type=float, default=0.05)
    args = ap.parse_args(argv)
    python = reference_python()
    print(f"threads {args.threads} (cores {os.cpu_count()}), one warm-up then the median of {args.repeat} "
          f"runs per side, load average {os.getloadavg()[0]:.2f}")
    results = []
    cases = {"oakland": oakland, "autzen": autzen}
    for name in args.only.split(","):
        xyz, labels = cases[name.strip()]()
        case(name.strip(), xyz, labels, args, python, results)
    print(f"summary (load average now {os.getloadavg()[0]:.2f}):")
    for name, value, target, ok in results:
        print(f"  {name:52s} {value:8.3f}  target {target:8s} {'ok' if ok else 'MISSED'}")
    return 0 if all(ok for *_, ok in results) else 1


if __name__ == "__main__":
    sys.exit(main())
