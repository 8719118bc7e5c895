"""The demo through profiles/slurm on a running SLURM cluster, checked against a local run.

    .venv/bin/python .ci/slurm/check_slurm_run.py [--work DIR]

Needs a cluster from .ci/slurm/start_cluster.sh (its env.sh sourced: PCSS_SLURM_DIR,
PCSS_SLURM_PARTITION, PCSS_SLURM_ACCOUNT). .ci/slurm/run.sh does start -> this -> stop.
WORK/data is a copy of the shared samples and PCSS_SHARED_DATA points at it for every run.

1. The profiles: a key set by both profiles/default (Snakemake's workflow profile, applied after
   --profile) and profiles/slurm with another value would silently replace the SLURM profile's.
2. A local run of the demo (`--cores all`, the default profile) in WORK/local, with the demo's
   config cut down to three of its datasets (PCSS_SLURM_CHECK_DATASETS; "all" for the whole
   demo), the same config file for every run.
3. The same config through `--profile profiles/slurm` in WORK/slurm. SLURM evidence: every job
   has a SLURM job id in Snakemake's output, a SLURM log under .snakemake/slurm_logs/ and a
   record in the cluster's job completion log (partition pcss from the profile's placeholder,
   the memory and time limit of the job); every output of a non-local rule was written inside a
   SLURM job (named in a SLURM log), the local rule (summary) was not; at least one SLURM job
   ran a group of several jobs (the profile's groups). Every file under results/ equals the
   local run's, byte for byte; a JSON or SVG file whose bytes differ must be equal without its
   wall-clock times (keys "seconds", "*_seconds") and, for SVG, without matplotlib's date and
   random ids; such files are listed.
4. A rule made to fail: the Oakland sample becomes text that is not a point cloud (so its two
   convert jobs are out of date and rerun): the workflow must fail, its error message must give
   the log path of each failed SLURM job, and that log must name the convert job, whose own log
   holds the reader's error.
5. The sample repaired, the same command: it must run only what is missing (the Oakland
   sample's jobs, and the jobs over all datasets that read them, such as the local summary);
   every other file under results/ is untouched (same mtime and content), and results/ equals
   the local run's again.
6. A GPU request (.ci/slurm/gpu_probe.smk: a rule with workflow/rules/resources.smk's
   gpu_resources()) through the same profile gets SLURM's GPU in PCSS_SLURM_GPU_PARTITION.

Each command runs under `timeout -s INT -k 30` (SIGINT makes Snakemake cancel its SLURM jobs and
stop); exit status 0 when every check passed, 1 otherwise, with one line per failure.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
SNAKEMAKE = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile")]
# Only for CI speed on a one-node cluster; none of these change what a job computes:
# squeue as the status command (no accounting database here), a short first status wait, and
# keep the SLURM logs of successful jobs (the evidence checked below).
CI_FLAGS = ["--slurm-status-command", "squeue", "--slurm-init-seconds-before-status-checks", "5",
            "--slurm-keep-successful-logs"]
LOCAL_TIMEOUT = 600
SLURM_TIMEOUT = 900   # one pretend GPU: the demo's three trainings run one after another
CORRUPT = Path("mls/oakland_part3_an.xyz_label_conf")
# The demo's datasets that the check runs (both runs, the same config): a synthetic scene (rule
# synthetic_scene), the Oakland sample (features per tile, ranking; the one made to fail) and a
# scan. The whole demo ("all") takes several times longer on a two-core CI machine.
DATASETS = os.environ.get("PCSS_SLURM_CHECK_DATASETS", "synthetic_frames,oakland_sample,semantickitti_sample")
SUBMITTED = re.compile(r"submitted with SLURM jobid (\d+) \(log: ([^)]+)\)")

failures: list[str] = []


def fail(msg: str) -> None:
    failures.append(msg)
    print(f"check_slurm_run: FAIL: {msg}", flush=True)


def note(msg: str) -> None:
    print(f"check_slurm_run: {msg}", flush=True)


def run(args: list[str], workdir: Path, env: dict, timeout: int, log: Path,
        snakefile: bool = True) -> subprocess.CompletedProcess:
    """Snakemake in workdir under timeout -s INT; stdout+stderr to log and returned."""
    snakemake = SNAKEMAKE if snakefile else SNAKEMAKE[:3]
    cmd = ["timeout", "-s", "INT", "-k", "30", str(timeout)] + snakemake + ["--directory", str(workdir)] + args
    t0 = time.monotonic()
    with open(log, "w") as fh:
        proc = subprocess.run(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, text=True,
                              timeout=timeout + 60, cwd=REPO)
    proc.stdout = log.read_text()
    note(f"{' '.join(args) or '(defaults)'} -> exit {proc.returncode} in {time.monotonic() - t0:.0f} s (log {log})")
    if proc.returncode in (124, 137):
        fail(f"snakemake ran past its {timeout} s limit (log {log})")
    return proc


def tree(folder: Path) -> dict[str, tuple[int, str]]:
    """relative path -> (mtime_ns, sha256) of every file below folder."""
    out = {}
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            out[str(path.relative_to(folder))] = (path.stat().st_mtime_ns,
                                                  hashlib.sha256(path.read_bytes()).hexdigest())
    return out


def check_config(work: Path) -> Path:
    """config/config.yaml cut down to DATASETS: every mapping keyed by dataset names keeps those."""
    cfg = yaml.safe_load((REPO / "config/config.yaml").read_text())
    names = set(cfg["datasets"])
    keep = names if DATASETS == "all" else set(DATASETS.split(","))
    if keep - names:
        raise SystemExit(f"check_slurm_run: PCSS_SLURM_CHECK_DATASETS names {sorted(keep - names)}, not in the demo")

    emptied = []

    def prune(x, top):
        if isinstance(x, dict):
            if x and set(x) <= names:
                x = {k: v for k, v in x.items() if k in keep}
                if not x:
                    emptied.append(top)
            return {k: prune(v, top or k) for k, v in x.items()}
        return x

    cfg = prune(cfg, None)
    # A stage whose per-dataset mapping lost every entry (no experiment on these datasets) goes.
    cfg = {k: v for k, v in cfg.items() if k not in emptied}
    # Chapter 3's trainings ask for the GPU, and the cluster has one pretend GPU: its three jobs
    # run one after another, about 5 minutes more on two cores. They run in the demo test
    # (tests/workflow/test_demo.py); PCSS_SLURM_CHECK_RANGE=1 puts them here too (measured 2026-12-15: 12
    # SLURM jobs, the GPU rules in the GPU partition, results/ equal to the local run's).
    if "range" in cfg and os.environ.get("PCSS_SLURM_CHECK_RANGE") != "1":
        cfg.pop("range")
        emptied.append("range")
    path = work / "config.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    note(f"config: the demo's {', '.join(sorted(keep))}" + (f", without {', '.join(emptied)}" if emptied else "")
         + f" ({path})")
    return path


def check_profiles() -> None:
    default = yaml.safe_load((REPO / "profiles/default/config.yaml").read_text()) or {}
    slurm = yaml.safe_load((REPO / "profiles/slurm/config.yaml").read_text()) or {}
    for key in sorted(set(default) & set(slurm)):
        if default[key] != slurm[key]:
            fail(f"profiles/default/config.yaml sets '{key}' ({default[key]!r}), which replaces "
                 f"profiles/slurm's ({slurm[key]!r}): Snakemake applies the workflow profile after "
                 f"--profile; remove '{key}' from profiles/default")


def jobcomp_records(path: Path) -> dict[str, dict[str, str]]:
    records = {}
    if path.exists():
        for line in path.read_text().splitlines():
            fields = dict(f.split("=", 1) for f in line.split() if "=" in f)
            if "JobId" in fields:
                records[fields["JobId"]] = fields
    return records


def node_memory() -> int:
    conf = Path(os.environ.get("SLURM_CONF", "/etc/slurm/slurm.conf"))
    m = re.search(r"RealMemory=(\d+)", conf.read_text()) if conf.is_file() else None
    return int(m.group(1)) if m else 0


# Rules that ask for a GPU (workflow/rules/resources.smk: gpu_resources()); their jobs go to the GPU partition.
GPU_RULES = {"train_range", "evaluate_range", "train_points", "evaluate_points"}


def expected_partition(log: str, partition: str) -> str:
    """The partition a job's log says it belongs in: a GPU rule's log folder is rule_<name>."""
    rule = Path(log).parent.name.removeprefix("rule_")
    gpu = os.environ.get("PCSS_SLURM_GPU_PARTITION")
    return gpu if gpu and rule in GPU_RULES else partition


def slurm_evidence(text: str, workdir: Path, cluster: Path, partition: str, want_failed: bool = False) -> dict[str, str]:
    """Every job Snakemake submitted: its SLURM log, and its record in the job completion log
    (in ``partition``, or the GPU partition for the rules that ask for a GPU)."""
    jobs = dict(SUBMITTED.findall(text))
    if not jobs:
        fail("no job was submitted to SLURM (no 'submitted with SLURM jobid' in Snakemake's output)")
        return jobs
    records = jobcomp_records(cluster / "jobcomp.log")
    # jobcomp/filetxt writes when a job ends; give slurmctld a moment for the last ones.
    deadline = time.monotonic() + 20
    while not set(jobs) <= set(records) and time.monotonic() < deadline:
        time.sleep(1)
        records = jobcomp_records(cluster / "jobcomp.log")
    whole_node = node_memory()
    states = {}
    for jobid, log in sorted(jobs.items(), key=lambda kv: int(kv[0])):
        if not Path(log).is_file():
            fail(f"SLURM job {jobid}: its log {log} is missing")
        elif not log.startswith(str(workdir / ".snakemake/slurm_logs")):
            fail(f"SLURM job {jobid}: log {log} is not under {workdir}/.snakemake/slurm_logs")
        rec = records.get(jobid)
        if rec is None:
            fail(f"SLURM job {jobid}: no record in {cluster}/jobcomp.log")
            continue
        states[jobid] = rec.get("JobState")
        want = expected_partition(log, partition)
        if rec.get("Partition") != want:
            fail(f"SLURM job {jobid} ({Path(log).parent.name}) ran in partition {rec.get('Partition')}, not {want}")
        if not rec.get("TimeLimit", "").isdigit():
            fail(f"SLURM job {jobid}: time limit {rec.get('TimeLimit')} (the job's runtime did not reach sbatch)")
        mem = re.search(r"mem=(\d+)M", rec.get("Tres", ""))
        if not mem or int(mem.group(1)) == whole_node:
            fail(f"SLURM job {jobid}: TRES {rec.get('Tres')} (the job's mem_mb did not reach sbatch)")
    counts = {s: list(states.values()).count(s) for s in sorted(set(states.values()))}
    note(f"{len(jobs)} SLURM jobs ({', '.join(f'{n} {s}' for s, n in counts.items())}), ids "
         f"{', '.join(sorted(jobs, key=int))}: each with its log, partition {partition} (GPU rules: the GPU "
         f"partition), a time limit and --mem")
    if want_failed and "FAILED" not in states.values():
        fail("no SLURM job ended FAILED although a rule was made to fail")
    return jobs


def jobs_run(text: str) -> list[dict]:
    """Every job in Snakemake's output: kind (rule, localrule, checkpoint, ...), rule, wildcards, outputs."""
    out = []
    for block in re.split(r"\n(?=[ \t]*\[[A-Z][a-z]{2} )", text):
        m = re.search(r"^[ \t]*(localrule|rule|localcheckpoint|checkpoint) (\w+):\n", block, re.M)
        if not m:
            continue
        w = re.search(r"^\s*wildcards: (.+)$", block, re.M)
        o = re.search(r"^\s*output: (.+)$", block, re.M)
        out.append({"kind": m.group(1), "rule": m.group(2), "wildcards": w.group(1).strip() if w else "",
                    "outputs": [x.strip() for x in o.group(1).split(",")] if o else []})
    return out


def label(job: dict) -> str:
    return job["rule"] + (f" ({job['wildcards']})" if job["wildcards"] else "")


TIMING_KEY = re.compile(r"(^|_)(seconds|secs|elapsed)$")
SVG_ID = re.compile(r"\b[mp][0-9a-f]{10}\b")


def without_timings(x):
    """A JSON document without its wall-clock entries (keys "seconds", "train_seconds", ...)."""
    if isinstance(x, dict):
        return {k: without_timings(v) for k, v in x.items() if not TIMING_KEY.search(str(k))}
    if isinstance(x, list):
        return [without_timings(v) for v in x]
    return x


def _tensors_as_bytes(x):
    """A checkpoint's tensors as (dtype, shape, bytes), so that two checkpoints compare with ==."""
    import torch

    if isinstance(x, torch.Tensor):
        return (str(x.dtype), tuple(x.shape), x.cpu().contiguous().numpy().tobytes())
    if isinstance(x, dict):
        return {k: _tensors_as_bytes(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_tensors_as_bytes(v) for v in x]
    return x


def normalised(path: Path):
    """What must be equal between two runs: JSON without timings; a torch checkpoint (.pt, read
    with weights_only) without the epochs' wall-clock seconds in its history; SVG without the
    date and the per-process random ids matplotlib gives clip paths and markers (svg.hashsalt
    unset)."""
    if path.suffix == ".json":
        return without_timings(json.loads(path.read_text()))
    if path.suffix == ".pt":
        import torch

        return without_timings(_tensors_as_bytes(torch.load(path, weights_only=True, map_location="cpu")))
    if path.suffix == ".svg":
        text = re.sub(r"<dc:date>[^<]*</dc:date>", "", path.read_text())
        ids: dict[str, str] = {}
        return SVG_ID.sub(lambda m: ids.setdefault(m.group(0), f"id{len(ids)}"), text)
    return None


def classify(first: Path, second: Path, normalise=None) -> tuple[dict, list[str], list[str], list[str], list[str]]:
    """Two results/ folders file by file: (the first's tree, the files whose bytes differ, those
    in one folder only, those equal once ``normalise`` (default ``normalised``) drops timings,
    those that differ in content)."""
    normalise = normalise or normalised
    ref, got = tree(first), tree(second)
    differ = sorted(p for p in set(ref) | set(got) if ref.get(p, (0, None))[1] != got.get(p, (0, None))[1])
    only = [p for p in differ if p not in got or p not in ref]
    both = [p for p in differ if p in got and p in ref]
    equal = {p for p in both if (a := normalise(first / p)) is not None and a == normalise(second / p)}
    return ref, differ, only, [p for p in both if p in equal], [p for p in both if p not in equal]


def compare(local: Path, slurm: Path) -> None:
    """Every file under results/ byte for byte; where bytes differ, JSON and SVG files are
    compared again without wall-clock times and matplotlib's random ids, and named."""
    ref, differ, one_side, timing, content = classify(local / "results", slurm / "results")
    only = [f"{p} (only in the {'local' if p in ref else 'SLURM'} run)" for p in one_side]
    real = []
    for p in content:
        if p.endswith(".json"):
            keys = sorted(json_diff(json.loads((local / "results" / p).read_text()),
                                    json.loads((slurm / "results" / p).read_text())))
            real.append(f"{p} (JSON {keys[:6]})")
        else:
            real.append(f"{p} (content)")
    same = len(ref) - len(differ)
    if only or real:
        fail(f"{len(only) + len(real)} of {len(ref)} result files differ between the local and the SLURM run: "
             + ", ".join((only + real)[:10]))
    if timing:
        note(f"{len(timing)} files differ only in wall-clock times or SVG date/ids (equal otherwise): "
             + ", ".join(timing[:8]) + (" ..." if len(timing) > 8 else ""))
    if not (only or real):
        note(f"results/ equal between the local and the SLURM run: {same} of {len(ref)} files byte-identical"
             + (f", {len(timing)} equal but for timings" if timing else ""))


def json_diff(a, b, path="") -> set[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        return {k2 for k in set(a) | set(b) for k2 in json_diff(a.get(k), b.get(k), f"{path}/{k}")}
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return {k2 for i, (x, y) in enumerate(zip(a, b)) for k2 in json_diff(x, y, f"{path}[{i}]")}
    return set() if a == b else {path or "/"}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", type=Path, help="working folder (default: a new temporary one)")
    args = ap.parse_args()
    cluster = Path(os.environ.get("PCSS_SLURM_DIR", "/tmp/pcss-slurm"))
    partition = os.environ.get("PCSS_SLURM_PARTITION")
    if not partition:
        print("check_slurm_run: source the cluster's env.sh first (start_cluster.sh prints where)", file=sys.stderr)
        return 2
    work = (args.work or Path(tempfile.mkdtemp(prefix="pcss-slurm-check-"))).resolve()
    work.mkdir(parents=True, exist_ok=True)
    note(f"working in {work}")

    # 1. profiles
    check_profiles()

    shared = Path(os.environ.get("PCSS_SHARED_DATA", REPO.parent / "shared" / "data")).resolve()
    data = work / "data"
    if data.exists():
        shutil.rmtree(data)
    shutil.copytree(shared, data)
    env = {**os.environ, "PCSS_SHARED_DATA": str(data), "PYTHONUNBUFFERED": "1"}
    env.pop("PCSS_DATASETS_ROOT", None)
    local, slurm, gpu = work / "local", work / "slurm", work / "gpu"
    for d in (local, slurm, gpu):
        if d.exists():
            shutil.rmtree(d)
        d.mkdir()

    configfile = ["--configfile", str(check_config(work))]

    # 2. local run
    res = run(["--cores", "all"] + configfile, local, env, LOCAL_TIMEOUT, work / "1-local.log")
    if res.returncode != 0:
        fail(f"the local run failed (log {work / '1-local.log'})")
        return report(work)

    # 3. the SLURM run
    profile = ["--profile", str(REPO / "profiles/slurm")] + CI_FLAGS
    full = run(profile + configfile, slurm, env, SLURM_TIMEOUT, work / "2-slurm.log")
    if full.returncode != 0:
        fail(f"the SLURM run failed (log {work / '2-slurm.log'})")
        return report(work)
    slurm_evidence(full.stdout, slurm, cluster, partition)
    slurm_logs = {p: p.read_text() for p in (slurm / ".snakemake/slurm_logs").rglob("*.log")}
    in_slurm = {o.strip() for t in slurm_logs.values() for line in re.findall(r"^\s*output: (.+)$", t, re.M)
                for o in line.split(",")}
    jobs = jobs_run(full.stdout)
    remote = [j for j in jobs if not j["kind"].startswith("local")]
    local_jobs = [j for j in jobs if j["kind"].startswith("local") and j["outputs"]]
    outside = [label(j) for j in remote if not set(j["outputs"]) <= in_slurm]
    inside = [label(j) for j in local_jobs if set(j["outputs"]) & in_slurm]
    if outside:
        fail(f"{len(outside)} jobs of non-local rules did not run inside a SLURM job: {outside[:5]}")
    if inside:
        fail(f"local rules ran inside SLURM jobs: {inside[:5]}")
    if remote and not outside and not inside:
        note(f"all {len(remote)} jobs of non-local rules ran inside SLURM jobs; the {len(local_jobs)} "
             f"local ones ({', '.join(sorted({j['rule'] for j in local_jobs}))}) on the submit host")
    grouped = [p for p, t in slurm_logs.items() if len(set(re.findall(r"^Finished jobid: (\d+)", t, re.M))) > 1]
    if grouped:
        note(f"{len(grouped)} SLURM jobs ran groups of several jobs")
    else:
        fail("no SLURM job ran a group of several jobs (profile: groups / group-components)")
    compare(local, slurm)

    # 4. a rule made to fail
    good = (data / CORRUPT).read_bytes()
    (data / CORRUPT).write_text("not a point cloud\n1 2\n")
    first = run(profile + configfile, slurm, env, SLURM_TIMEOUT, work / "3-slurm-failing.log")
    if first.returncode == 0:
        fail("the SLURM run with a corrupt sample succeeded; it must fail")
    logs = slurm_evidence(first.stdout, slurm, cluster, partition, want_failed=True)
    records = jobcomp_records(cluster / "jobcomp.log")
    failed = sorted((j for j in logs if records.get(j, {}).get("JobState") == "FAILED"), key=int)
    for jobid in failed:
        log = Path(logs[jobid])
        if f"log: {log} " not in first.stdout:
            fail(f"the error message does not give the log path {log} of failed SLURM job {jobid}")
            continue
        text = log.read_text() if log.is_file() else ""
        rule_logs = sorted(set(re.findall(r"Error in rule convert:.*?log: (logs/convert/oakland_sample/\w+\.log)", text, re.S)))
        rule_text = "".join((slurm / r).read_text() for r in rule_logs if (slurm / r).is_file())
        if not rule_logs or "CloudFormatError" not in rule_text or CORRUPT.name not in rule_text:
            fail(f"SLURM log {log} of failed job {jobid} does not lead to the convert error (rule logs named: {rule_logs})")
        else:
            note(f"failed SLURM job {jobid}: the error message gives its log {log}, which names "
                 f"{', '.join(rule_logs)}, which holds the CloudFormatError")

    # 5. repaired: the rerun runs only what is missing
    (data / CORRUPT).write_bytes(good)
    before = tree(slurm / "results")
    second = run(profile + configfile, slurm, env, SLURM_TIMEOUT, work / "4-slurm-rerun.log")
    if second.returncode != 0:
        fail(f"the SLURM rerun after the repair failed (log {work / '4-slurm-rerun.log'})")
        return report(work)
    slurm_evidence(second.stdout, slurm, cluster, partition)
    ran = jobs_run(second.stdout)
    # Allowed: the Oakland sample's jobs, and jobs over all datasets (no dataset wildcard) that read them.
    stray = [label(j) for j in ran if "dataset=" in j["wildcards"] and "dataset=oakland_sample" not in j["wildcards"]]
    if stray:
        fail(f"the rerun ran jobs that were neither missing nor downstream of what was: {stray[:6]}")
    if not any(j["rule"] == "convert" and "oakland_sample" in j["wildcards"] for j in ran):
        fail("the rerun did not run the convert jobs that had failed")
    after = tree(slurm / "results")
    rerun_outputs = tuple(o.removeprefix("results/") for j in ran for o in j["outputs"])
    redone = sorted(p for p, v in before.items() if after.get(p) != v and not p.startswith(rerun_outputs))
    if redone:
        fail(f"the rerun rewrote {len(redone)} files that no job of it wrote: {redone[:5]}")
    if not stray and not redone:
        kept = sum(1 for p in before if not p.startswith(rerun_outputs))
        note(f"rerun ran only {', '.join(sorted(label(j) for j in ran))}; the other {kept} result files are untouched")
    compare(local, slurm)

    # 6. a GPU request: gpu_resources() in a rule -> sbatch --gpus in the GPU partition
    gpu_partition = os.environ.get("PCSS_SLURM_GPU_PARTITION")
    if gpu_partition:
        probe = ["-s", str(REPO / ".ci/slurm/gpu_probe.smk")] + profile
        res = run(probe, gpu, env, SLURM_TIMEOUT, work / "5-gpu-probe.log", snakefile=False)
        got = dict(l.split("=", 1) for l in (gpu / "gpu_probe.txt").read_text().split()) if (gpu / "gpu_probe.txt").is_file() else {}
        if res.returncode != 0 or got.get("SLURM_JOB_PARTITION") != gpu_partition or got.get("SLURM_GPUS_ON_NODE") != "1" \
                or not got.get("CUDA_VISIBLE_DEVICES"):
            fail(f"the GPU probe did not get a GPU in partition {gpu_partition}: {got or 'no output'} (log {work / '5-gpu-probe.log'})")
        else:
            slurm_evidence(res.stdout, gpu, cluster, gpu_partition)
            note(f"GPU probe: SLURM job {got.get('SLURM_JOB_ID')} in partition {gpu_partition} with "
                 f"SLURM_GPUS_ON_NODE=1, CUDA_VISIBLE_DEVICES={got['CUDA_VISIBLE_DEVICES']}")
    return report(work)


def report(work: Path) -> int:
    if failures:
        print(f"check_slurm_run: {len(failures)} check(s) failed; logs in {work}", flush=True)
        return 1
    print("check_slurm_run: all checks passed", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
