"""Job-seconds per rule and core use of one Snakemake run, from its log (issue 25).

    .venv/bin/python benchmarks/job_usage.py .snakemake/log/<run>.snakemake.log [--cores 2]
    .venv/bin/python benchmarks/job_usage.py BEFORE.log AFTER.log     # two runs side by side

Reads the log's own timestamps (one-second resolution): a job starts at the timestamp above its
`rule X:` block and ends at the one above its `Finished jobid: N`. Busy core-seconds count each
job's reserved threads (capped at --cores), which is what the scheduler could not give to another
job; core use is busy core-seconds over wall seconds x cores, the wall being the first to the last
timestamp of the log.
"""
from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

_STAMP = re.compile(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]$")
_START = re.compile(r"^(?:local)?(?:rule|checkpoint) (\w+):$")
_JOBID = re.compile(r"^\s+jobid: (\d+)$")
_THREADS = re.compile(r"^\s+threads: (\d+)$")
_END = re.compile(r"^Finished jobid: (\d+) \(Rule: (\w+)\)$")


@dataclass
class Job:
    rule: str
    start: float
    threads: int = 1
    end: float | None = None


def parse(path: Path) -> tuple[list[Job], float, float]:
    """The finished jobs of one log, and its first and last timestamps (epoch seconds)."""
    jobs: dict[int, Job] = {}
    now = first = None
    pending: Job | None = None    # a rule block whose jobid line has not come yet
    current: Job | None = None    # the block being read (its threads line)
    for line in path.read_text(errors="replace").splitlines():
        if m := _STAMP.match(line):
            now = datetime.strptime(m.group(1), "%a %b %d %H:%M:%S %Y").timestamp()
            first = now if first is None else first
        elif (m := _START.match(line)) and now is not None:
            pending, current = Job(m.group(1), now), None
        elif (m := _JOBID.match(line)) and pending is not None:
            jobs[int(m.group(1))] = current = pending
            pending = None
        elif (m := _THREADS.match(line)) and current is not None:
            current.threads = int(m.group(1))
        elif (m := _END.match(line)) and int(m.group(1)) in jobs:
            jobs[int(m.group(1))].end = now
            current = None
    if first is None:
        raise SystemExit(f"job_usage: {path}: no Snakemake timestamps in this file")
    return [j for j in jobs.values() if j.end is not None], first, now


def summary(path: Path, cores: int) -> dict:
    jobs, first, last = parse(path)
    rules: dict[str, list[float]] = {}
    for j in jobs:
        row = rules.setdefault(j.rule, [0, 0.0])
        row[0] += 1
        row[1] += j.end - j.start
    wall = max(last - first, 1.0)
    busy = sum((j.end - j.start) * min(j.threads, cores) for j in jobs)
    return {"path": path, "rules": rules, "jobs": len(jobs), "job_seconds": sum(r[1] for r in rules.values()),
            "wall": wall, "busy": busy, "use": busy / (wall * cores)}


def idle_spans(path: Path, cores: int, top: int = 10) -> list[tuple[float, float, int, str]]:
    """The longest spans with fewer than ``cores`` threads busy: (start, seconds, busy threads,
    the rule of the job that finished at the span's start)."""
    jobs, first, last = parse(path)
    events = sorted({first, last, *(j.start for j in jobs), *(j.end for j in jobs)})
    spans = []
    for a, b in zip(events, events[1:]):
        busy = sum(min(j.threads, cores) for j in jobs if j.start <= a and j.end >= b)
        if busy < cores:
            before = [j.rule for j in jobs if j.end == a]
            spans.append((a, b - a, busy, ",".join(sorted(set(before))) or "-"))
    # merge neighbours with the same busy count
    return sorted(spans, key=lambda s: -s[1] * (cores - s[2]))[:top]


def print_one(s: dict, cores: int) -> None:
    print(f"{s['path']}")
    print(f"| rule | jobs | job-seconds | per job |\n|---|---|---|---|")
    for rule, (n, secs) in sorted(s["rules"].items(), key=lambda kv: -kv[1][1]):
        print(f"| {rule} | {n} | {secs:.0f} | {secs / n:.1f} |")
    print(f"| **all** | {s['jobs']} | {s['job_seconds']:.0f} | |")
    print(f"wall {s['wall']:.0f} s ({s['wall'] / 60:.1f} min); busy {s['busy']:.0f} core-seconds of "
          f"{s['wall'] * cores:.0f}: core use {100 * s['use']:.1f} % of {cores} cores")


def print_pair(a: dict, b: dict, cores: int) -> None:
    print(f"before: {a['path']}\nafter:  {b['path']}")
    print("| rule | jobs before | job-s before | jobs after | job-s after |\n|---|---|---|---|---|")
    names = sorted(set(a["rules"]) | set(b["rules"]), key=lambda r: -max(a["rules"].get(r, [0, 0])[1],
                                                                         b["rules"].get(r, [0, 0])[1]))
    for r in names:
        (n1, s1), (n2, s2) = a["rules"].get(r, [0, 0.0]), b["rules"].get(r, [0, 0.0])
        print(f"| {r} | {n1} | {s1:.0f} | {n2} | {s2:.0f} |")
    print(f"| **all** | {a['jobs']} | {a['job_seconds']:.0f} | {b['jobs']} | {b['job_seconds']:.0f} |")
    for tag, s in (("before", a), ("after", b)):
        print(f"{tag}: wall {s['wall']:.0f} s ({s['wall'] / 60:.1f} min), core use {100 * s['use']:.1f} % of {cores} cores")
    print(f"wall after / before: {b['wall'] / a['wall']:.3f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="+", type=Path, help="one Snakemake log, or two (before, after)")
    ap.add_argument("--cores", type=int, default=2, help="the run's --cores (default 2)")
    ap.add_argument("--idle", action="store_true", help="also list the longest spans of idle cores")
    args = ap.parse_args(argv)
    if len(args.logs) > 2:
        ap.error("give one log, or two to compare")
    for p in args.logs:
        if not p.is_file():
            ap.error(f"{p}: no such file")
    runs = [summary(p, args.cores) for p in args.logs]
    print_one(runs[0], args.cores) if len(runs) == 1 else print_pair(*runs, args.cores)
    if args.idle:
        for p in args.logs:
            spans = idle_spans(p, args.cores)
            idle = sum(d * (args.cores - b) for _, d, b, _ in idle_spans(p, args.cores, top=10**9))
            print(f"{p}: {idle:.0f} idle core-seconds; the longest spans (after the job that ended there):")
            for start, secs, busy, rule in spans:
                print(f"  {datetime.fromtimestamp(start):%H:%M:%S} {secs:4.0f} s with {busy} of {args.cores} "
                      f"busy, after {rule}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
