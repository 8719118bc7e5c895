"""Speed and memory of pcss.features against jakteristics and pgeof, measured in one run.

    .venv/bin/python benchmarks/features_speed.py [--quick] [--threads 2] [--repeat 3]
        [--only als,mls,mls-radius,mls-knn,memory,e2e] [--no-reference]

Cases (the same points and the same features: jakteristics' nine eigen features, which cover
pgeof's eight selected ones; pcss's time for its whole geometric set, 14 features with
roughness and height difference, is printed too, without a target):

(a) airborne: the Autzen sample in metres (``$PCSS_SHARED_DATA/als/autzen_class.las``)
    replicated side by side to ~1M points, radii 0.5, 1, 1.5, 2, 3 m. Targets: >= 20x
    jakteristics (``compute_features``, one call per radius, ``num_threads``) and >= 4x pgeof
    (``compute_features_selected``, one call per radius, float64).
(b) mobile: a synthetic MLS street of ~1M points (ground with density falling off across the
    track, ~900 pts/m² at the track, two facades, poles, shrubs, 5 mm noise), radii 0.5 and
    1 m together: >= 4x jakteristics. kNN k = 100 within 0.5 m: >= 2x jakteristics
    (``max_k_neighbors=100``: the first 100 found, not the nearest, so it does less than a
    true kNN), >= 1.5x pgeof (its kNN path: ``radius_search(..., 0.5, 100)``, float32 on
    centred coordinates, then ``compute_features`` on the neighbour lists).
(e2e) end to end (``--only e2e``): the airborne points written to a LAS file once, then the
    real ``pcss features IN OUT.parquet --radii 0.5 1 1.5 2 3 --features <the nine>
    --threads T`` in a subprocess against a jakteristics script in a subprocess (read the LAS
    with laspy, the same nine features at the same five radii, write them to Parquet as
    float32), alternating, the median of ``--repeat`` runs each (at least 3). Target: >= 12x.
(c) memory: 4M points (Autzen replicated), all five radii and all 14 geometric features (71
    columns), in a fresh subprocess: its peak resident memory under 2048 MB (VmHWM; its
    ru_maxrss is printed too, but Linux lets a vfork-ed child inherit the parent's peak).

Every contender, pcss and each reference alike, gets one untimed full-size warm-up run and
then the median of N timed runs (``--repeat N``, default 3; end to end at least 3): numba
compilation, imports and the process's first touch of its memory are excluded for all. Every
line also shows CPU seconds (all threads of this process): on a shared machine other jobs
change wall times (and so the ratios) far more than CPU times; the load average is printed.
``--quick`` shrinks every cloud ~8x (targets still checked, but they are calibrated at 1M:
at 110k points fixed costs weigh more). Exit status 1 if any target is missed.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
FEET = 0.3048006096012192
RADII = (0.5, 1.0, 1.5, 2.0, 3.0)
JAK_FEATURES = ["eigenvalue_sum", "omnivariance", "eigenentropy", "anisotropy", "planarity",
                "linearity", "surface_variation", "sphericity", "verticality"]
# The same nine in pcss's names (pgeof's eight selected features map onto a subset of them)
SAME_FEATURES = ["sum_of_eigenvalues", "omnivariance", "eigenentropy", "anisotropy", "planarity",
                 "linearity", "surface_variation", "sphericity", "verticality"]
MEMORY_BAR_MB = 2048


def autzen(copies_target: int) -> np.ndarray:
    """Autzen in metres, tiled side by side to about ``copies_target`` points."""
    import laspy
    root = Path(os.environ.get("PCSS_SHARED_DATA", REPO.parent / "shared" / "data"))
    las = laspy.read(root / "als" / "autzen_class.las")
    xyz = np.column_stack([las.x, las.y, las.z]) * FEET
    copies = max(1, round(copies_target / len(xyz)))
    side = int(np.ceil(np.sqrt(copies)))
    ext = xyz.max(0) - xyz.min(0) + 10.0
    tiles = [xyz + [ext[0] * (i % side), ext[1] * (i // side), 0.0] for i in range(copies)]
    return np.ascontiguousarray(np.concatenate(tiles))


def mls_street(n_target: int, seed: int = 0) -> np.ndarray:
    """A synthetic mobile-mapping street: ground, facades, poles, shrubs, 5 mm noise."""
    rng = np.random.default_rng(seed)
    length = 90.0 * n_target / 1_000_000
    half, peak, h_scan = 8.0, 900.0, 2.0
    # ground: density peak / (1 + (y / 4)^2) across the track (y = 0)
    n = int(peak * length * 4.0 * 2 * np.arctan(half / 4.0))
    y = 4.0 * np.tan(rng.uniform(-np.arctan(half / 4), np.arctan(half / 4), n))
    ground = np.column_stack([rng.uniform(0, length, n), y, np.zeros(n)])
    # facades at y = +-half, 8 m high, density falling with range from the scanner
    parts = [ground]
    for side in (-1.0, 1.0):
        m = int(0.27 * peak * length * 8.0)
        z = h_scan + half * np.tan(rng.uniform(np.arctan(-h_scan / half),
                                               np.arctan((8.0 - h_scan) / half), m))
        parts.append(np.column_stack([rng.uniform(0, length, m), np.full(m, side * half), z]))
    for x in np.arange(5.0, length, 15.0):   # poles: radius 0.12 m, 7 m high
        m = 3000
        a = rng.uniform(0, 2 * np.pi, m)
        parts.append(np.column_stack([x + 0.12 * np.cos(a), -6.0 + 0.12 * np.sin(a),
                                      rng.uniform(0, 7, m)]))
    for x in np.arange(10.0, length, 20.0):  # shrubs: isotropic blobs
        m = 6000
        parts.append(rng.normal([x, 6.0, 1.0], 0.6, (m, 3)))
    xyz = np.concatenate(parts)
    xyz += rng.normal(0, 0.005, xyz.shape)
    return xyz[rng.permutation(len(xyz))]


CPU = {}   # id of a timing -> median CPU seconds of this process (all threads)


def timed(fn, repeat: int) -> float:
    """Median wall seconds of ``repeat`` calls after one untimed warm-up call; the median CPU
    seconds go to CPU. Every in-process contender is timed here, so all get the same terms."""
    # The warm-up compiles (or loads) numba kernels and lets the process take its memory from
    # the OS once. On this VM the first touch of fresh memory is slow: 178 MB took 0.50 s the
    # first time in a process and 0.03 s after (measured), a cost of the machine that a feature
    # job pays once, not of the method.
    fn()
    walls, cpus = [], []
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    wall = float(np.median(walls))
    CPU[wall] = float(np.median(cpus))
    return wall


def run_pcss(xyz, spec, threads, repeat, features=SAME_FEATURES):
    from pcss.features import compute_features
    out = {}
    # the previous result is dropped before the next run (as a job's would be), not held
    # beside it: holding it made each run take (slow, see above) fresh memory from the OS
    t = timed(lambda: (out.clear(), out.update(compute_features(xyz, spec, features,
                                                                threads=threads))), repeat)
    counts = {k: float(v.mean()) for k, v in out.items() if k.startswith("neighbours_")}
    return t, counts


def run_pcss_full(xyz, spec, threads, repeat):
    """The whole geometric set (14 features), for information."""
    from pcss.features import GEOMETRIC
    t, _ = run_pcss(xyz, spec, threads, repeat, list(GEOMETRIC))
    print(f"  pcss, all {len(GEOMETRIC)} geometric features: {t:8.3f} s  "
          f"{len(xyz) / t / 1e6:7.3f} M points/s (no target)")


def run_jakteristics(xyz, radii, threads, repeat, max_k=50000):
    import jakteristics
    from jakteristics import ckdtree

    def go():
        tree = ckdtree.ckdtree.cKDTree(xyz)   # one tree for all radii (jakteristics' own cKDTree)
        for r in radii:
            jakteristics.compute_features(xyz, r, kdtree=tree, num_threads=threads,
                                          feature_names=JAK_FEATURES, max_k_neighbors=max_k)
    return timed(go, repeat)


def run_pgeof(xyz, radii, repeat, max_knn=100000):
    import pgeof
    F = pgeof.EFeatureID
    sel = [F.Linearity, F.Planarity, F.Scattering, F.Verticality, F.Curvature, F.Eigentropy,
           F.Surface, F.Volume]

    def go():
        for r in radii:
            pgeof.compute_features_selected(xyz, r, max_knn, sel)
    return timed(go, repeat)


def run_pgeof_knn(xyz, k, distance, repeat):
    """pgeof's kNN path: ``radius_search`` (its k nearest within the distance, float32, on
    centred coordinates) and ``compute_features`` on the neighbour lists."""
    import pgeof
    xyz32 = np.ascontiguousarray(xyz - xyz.min(axis=0), dtype=np.float32)

    def go():
        nn, _ = pgeof.radius_search(xyz32, xyz32, distance, k)
        valid = nn >= 0
        ptr = np.zeros(len(nn) + 1, np.uint32)
        np.cumsum(valid.sum(axis=1), out=ptr[1:])
        pgeof.compute_features(xyz32, nn[valid].astype(np.uint32), ptr, 1)
    return timed(go, repeat)


def report(name, n, t_ours, refs, targets, results):
    """Wall-clock ratios decide the targets; CPU seconds (all threads of this process, which
    other jobs on a shared machine hardly change) are printed beside them."""
    c_ours = CPU.get(t_ours, float("nan"))
    print(f"  pcss: {t_ours:8.3f} s  {n / t_ours / 1e6:7.3f} M points/s  (cpu {c_ours:.2f} s)")
    for ref, t_ref in refs.items():
        ratio = t_ref / t_ours
        target = targets.get(ref)
        ok = target is None or ratio >= target
        mark = "" if target is None else f"  target >= {target}x {'ok' if ok else 'MISSED'}"
        c_ref = CPU.get(t_ref, float("nan"))
        print(f"  {ref:12s} {t_ref:8.3f} s  {n / t_ref / 1e6:7.3f} M points/s  "
              f"ratio {ref}/pcss {ratio:6.2f}x{mark}  (cpu {c_ref:.2f} s, cpu ratio "
              f"{c_ref / c_ours:.2f}x)")
        results.append((f"{name} vs {ref}", ratio, target, ok))


def compare(args, results, name, xyz, spec, references, targets):
    """pcss on ``spec`` (the shared features, then all 14), then each reference (name ->
    zero-argument runner, skipped with --no-reference), then the ratios against ``targets``."""
    t, counts = run_pcss(xyz, spec, args.threads, args.repeat)
    print("  mean neighbours:", {k: round(v, 1) for k, v in counts.items()})
    run_pcss_full(xyz, spec, args.threads, args.repeat)
    refs = {ref: run() for ref, run in references.items()} if args.reference else {}
    report(name, len(xyz), t, refs, targets, results)


def case_als(args, results):
    xyz = autzen(args.scale * 1_000_000)
    print(f"(a) airborne: Autzen x{len(xyz) // 110000}, {len(xyz):,} points, radii {RADII}")
    compare(args, results, "airborne r0.5-1-1.5-2-3", xyz, "r0.5-1-1.5-2-3", {
        "jakteristics": lambda: run_jakteristics(xyz, RADII, args.threads, args.repeat),
        "pgeof": lambda: run_pgeof(xyz, RADII, args.repeat),
    }, {"jakteristics": 20, "pgeof": 4})


def case_mls(args, results):
    case_mls_radius(args, results)
    case_mls_knn(args, results)


def case_mls_radius(args, results):
    xyz = mls_street(args.scale * 1_000_000)
    print(f"(b) mobile: synthetic street, {len(xyz):,} points, radii 0.5 and 1 m")
    compare(args, results, "mobile r0.5-1", xyz, "r0.5-1", {
        "jakteristics": lambda: run_jakteristics(xyz, (0.5, 1.0), args.threads, args.repeat),
        "pgeof": lambda: run_pgeof(xyz, (0.5, 1.0), args.repeat),
    }, {"jakteristics": 4})


def case_mls_knn(args, results):
    xyz = mls_street(args.scale * 1_000_000)
    print(f"(b) mobile: kNN k=100 within 0.5 m, {len(xyz):,} points")
    compare(args, results, "mobile k100-d0.5", xyz, "k100-d0.5", {
        "jakteristics": lambda: run_jakteristics(xyz, (0.5,), args.threads, args.repeat,
                                                 max_k=100),
        "pgeof": lambda: run_pgeof_knn(xyz, 100, 0.5, args.repeat),
    }, {"jakteristics": 2, "pgeof": 1.5})


def _peak_mb() -> tuple[float, float]:
    """(VmHWM, ru_maxrss) of this process in MB.

    ru_maxrss is not enough on its own: Linux carries the parent's peak over into a child
    started with vfork + exec (as Python's subprocess does), so a child of a big parent
    reports at least the parent's peak. VmHWM belongs to the child's own address space.
    """
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    try:
        with open("/proc/self/status") as f:
            hwm = next(int(line.split()[1]) for line in f if line.startswith("VmHWM:")) / 1024
    except (OSError, StopIteration):
        hwm = rss
    return hwm, rss


def _memory_child(n_points: int, threads: int) -> None:
    from pcss.features import compute_features
    xyz = autzen(n_points)
    t = time.perf_counter()
    out = compute_features(xyz, "r0.5-1-1.5-2-3", threads=threads)
    elapsed = time.perf_counter() - t
    hwm, rss = _peak_mb()
    print(json.dumps({"points": len(xyz), "columns": len(out), "seconds": elapsed,
                      "peak_mb": hwm, "ru_maxrss_mb": rss}))


def case_memory(args, results):
    n = int(4_000_000 * args.scale)
    cmd = [sys.executable, __file__, "--memory-child", str(n), "--threads", str(args.threads)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    if proc.returncode != 0:
        print(proc.stderr)
        results.append(("memory 4M x 5 radii", float("nan"), MEMORY_BAR_MB, False))
        return
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    ok = info["peak_mb"] < MEMORY_BAR_MB
    print(f"(c) memory: {info['points']:,} points, 5 radii, {info['columns']} columns: peak "
          f"{info['peak_mb']:.0f} MB (VmHWM; ru_maxrss {info['ru_maxrss_mb']:.0f} MB) "
          f"(bar {MEMORY_BAR_MB} MB) {'ok' if ok else 'MISSED'}; "
          f"{info['seconds']:.2f} s, {info['points'] / info['seconds'] / 1e6:.3f} M points/s")
    results.append(("memory peak MB", info["peak_mb"], MEMORY_BAR_MB, ok))


JAK_SCRIPT = """
import sys
import jakteristics
import laspy
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from jakteristics import ckdtree

names, radii, threads = sys.argv[3].split(","), [float(r) for r in sys.argv[4].split(",")], int(sys.argv[5])
las = laspy.read(sys.argv[1])
xyz = np.column_stack([las.x, las.y, las.z])
tree = ckdtree.ckdtree.cKDTree(xyz)
columns = {}
for r in radii:
    feats = jakteristics.compute_features(xyz, r, kdtree=tree, num_threads=threads,
                                          feature_names=names, max_k_neighbors=50000)
    for i, name in enumerate(names):
        columns[f"{name}_r{r:g}"] = feats[:, i].astype(np.float32)
pq.write_table(pa.table(columns), sys.argv[2])
"""


def _pcss_command() -> list[str]:
    """The installed console script beside this interpreter, else ``python -m pcss.cli``."""
    script = Path(sys.executable).parent / "pcss"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "pcss.cli"]


def _wall(cmd: list[str]) -> float:
    """Wall seconds of a subprocess; its CPU seconds (user + system, all threads) go to CPU."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd[:2]} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    CPU[elapsed] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return elapsed


def case_e2e(args, results):
    """``pcss features`` against the jakteristics script, both end to end in subprocesses."""
    import tempfile

    import laspy
    xyz = autzen(args.scale * 1_000_000)
    repeat = max(3, args.repeat)
    radii = " ".join(f"{r:g}" for r in RADII)
    print(f"(e2e) end to end: Autzen x{len(xyz) // 110000}, {len(xyz):,} points, radii {radii}, "
          f"the nine shared features, {args.threads} threads, median of {repeat} alternating runs")
    with tempfile.TemporaryDirectory(prefix="pcss-e2e-") as tmp:
        src, script = Path(tmp) / "als.las", Path(tmp) / "jak.py"
        header = laspy.LasHeader(point_format=1, version="1.2")
        header.scales, header.offsets = np.full(3, 0.001), np.floor(xyz.min(axis=0))
        las = laspy.LasData(header)
        las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
        las.write(str(src))
        script.write_text(JAK_SCRIPT)
        ours = [*_pcss_command(), "features", str(src), str(Path(tmp) / "pcss.parquet"),
                "--radii", *radii.split(), "--features", *SAME_FEATURES,
                "--threads", str(args.threads)]
        ref = [sys.executable, str(script), str(src), str(Path(tmp) / "jak.parquet"),
               ",".join(JAK_FEATURES), ",".join(map(str, RADII)), str(args.threads)]
        # one untimed warm-up each, as in timed(): numba's kernel cache (once per install) and
        # the OS file cache of the input and of each side's modules
        for cmd in (ours, ref) if args.reference else (ours,):
            _wall(cmd)
        version = float(np.median([_wall([*_pcss_command(), "--version"]) for _ in range(3)]))
        print(f"  pcss --version: {version:.3f} s")
        t_ours, t_ref = [], []
        for i in range(repeat):
            t_ours.append(_wall(ours))
            if args.reference:
                t_ref.append(_wall(ref))
            print(f"  run {i + 1}: pcss features {t_ours[-1]:.2f} s (cpu {CPU[t_ours[-1]]:.2f} s)"
                  + (f", jakteristics script {t_ref[-1]:.2f} s (cpu {CPU[t_ref[-1]]:.2f} s)"
                     if t_ref else ""), flush=True)
    ours_s = float(np.median(t_ours))
    ours_cpu = float(np.median([CPU[t] for t in t_ours]))
    print(f"  pcss features (subprocess): {ours_s:8.3f} s  {len(xyz) / ours_s / 1e6:7.3f} M points/s"
          f"  (cpu {ours_cpu:.2f} s)")
    if t_ref:
        ref_s = float(np.median(t_ref))
        ref_cpu = float(np.median([CPU[t] for t in t_ref]))
        ratio = ref_s / ours_s
        ok = ratio >= 12
        print(f"  jakteristics script:        {ref_s:8.3f} s  ratio jakteristics/pcss {ratio:6.2f}x"
              f"  target >= 12x {'ok' if ok else 'MISSED'}  (cpu {ref_cpu:.2f} s, cpu ratio "
              f"{ref_cpu / ours_cpu:.2f}x)")
        results.append(("end to end vs jakteristics script", ratio, 12, ok))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="clouds ~8x smaller")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3,
                    help="timed runs per contender, after one warm-up (median taken)")
    ap.add_argument("--only", default="als,mls,memory", help="comma list of als, mls (= mls-radius and mls-knn), memory, e2e")
    ap.add_argument("--no-reference", dest="reference", action="store_false")
    ap.add_argument("--memory-child", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.memory_child:
        _memory_child(args.memory_child, args.threads)
        return 0
    args.scale = 0.125 if args.quick else 1.0
    import numba
    print(f"threads {args.threads} (cores {os.cpu_count()}), numba {numba.__version__}, "
          f"every contender: 1 warm-up, median of {args.repeat} runs, "
          f"load average at start {os.getloadavg()[0]:.2f}")
    results = []
    cases = {"als": case_als, "mls": case_mls, "mls-radius": case_mls_radius,
             "mls-knn": case_mls_knn, "memory": case_memory, "e2e": case_e2e}
    for name in args.only.split(","):
        cases[name.strip()](args, results)
    missed = [r for r in results if not r[3]]
    print(f"summary (load average now {os.getloadavg()[0]:.2f}):")
    for name, value, target, ok in results:
        print(f"  {name:40s} {value:9.2f}  target {target}  {'ok' if ok else 'MISSED'}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
