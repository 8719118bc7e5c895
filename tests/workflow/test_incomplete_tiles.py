"""Incomplete feature outputs after the ``convert`` checkpoint, in a copy of the workflow on a
tiny synthetic split (two tiles, feature spec r1, one feature job and part folder per tile).

What Snakemake (9.27) does, shown here:

- It looks at its incomplete markers (``.snakemake/incomplete/<urlsafe-base64 of the output
  path>``) once, for the jobs of the DAG it first builds (``DAG.check_incomplete`` in
  ``DAG.init``). The feature jobs are not in that DAG: they are added when the
  checkpoint's output is found (``update_checkpoint_dependencies``), and nothing checks their
  markers. So a marker planted for a feature table gives "Nothing to be done", and the marker
  stays; the same marker for an output made before the checkpoint (the synthetic scene) has
  its job rerun (the default profile sets ``rerun-incomplete``), as does the manifest's (its
  job is in the first DAG, waiting on the checkpoint).
- After SIGKILL of the Snakemake process alone while a feature job runs, the job's process
  goes on and finishes its table (written atomically); the rerun (after ``--unlock``) redoes
  only the jobs whose outputs are missing, takes that table as done and leaves its marker.
  Such a table is complete and belongs to its tile (the guard below accepts it): nothing needs
  redoing. Had the job died first, the atomic write would have left no table, and Snakemake
  reruns a job whose output is missing.

So it is Snakemake's behaviour for jobs created after a checkpoint, and the consumer guards
against it: each feature table carries a completeness record (``pcss.features.sets``) that the
manifest job and every reader check against the tile. A table that is stale or not whole (here
one computed for another tile) stops the run at the manifest, naming the table and the tile;
nothing else is lost, and deleting the table and rerunning recomputes it.
"""

from __future__ import annotations

import base64
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]
CONFIG = {"seed": 1, "synthetic": {"als": {"length": 200, "width": 50, "density": 2}},
          "datasets": {"synthetic_als": {}}, "features": {"synthetic_als": ["r1"]},
          "threads": {"features": 1}, "feature_job_points": 1}   # a feature job (a part folder) per tile
FEATURES = "results/features/synthetic_als/train/r1"
TARGET = f"{FEATURES}/manifest.json"
TILES = ("0_0", "1_0")
PARTS = {"0_0": "part0", "1_0": "part1"}

pytestmark = pytest.mark.slow


def _copy_workflow(out: Path) -> Path:
    """The checkout's workflow files (tracked, and untracked but not ignored) in ``out``."""
    files = subprocess.run(["git", "-C", str(REPO_ROOT), "ls-files", "-z", "-c", "-o", "--exclude-standard",
                            "Snakefile", "workflow", "config", "profiles"],
                           capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        if (REPO_ROOT / name).is_file():
            (out / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO_ROOT / name, out / name)
    (out / "config.yaml").write_text(yaml.safe_dump(CONFIG))
    return out


def _command(*args: str, cores: int = 2) -> list[str]:
    return [sys.executable, "-m", "snakemake", TARGET, "--cores", str(cores), "--configfile", "config.yaml", *args]


def _snakemake(work: Path, *args: str, cores: int = 2) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.run(_command(*args, cores=cores), cwd=work, env=env, capture_output=True, text=True,
                          timeout=300)


def _marker(work: Path, output: str) -> Path:
    return work / ".snakemake" / "incomplete" / base64.urlsafe_b64encode(output.encode()).decode()


def _plant(work: Path, output: str) -> Path:
    marker = _marker(work, output)
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text('{"external_jobid": null}')
    return marker


def _table(tile: str) -> str:
    return f"{FEATURES}/{PARTS[tile]}/{tile}.parquet"


def _part(tile: str) -> str:
    """The output of the tile's feature job: the folder that holds its table."""
    return f"{FEATURES}/{PARTS[tile]}"


def _jobs(result: subprocess.CompletedProcess, rule: str) -> int:
    """How many jobs of ``rule`` the run (or dry run) lists."""
    return len(re.findall(rf"^(?:local)?rule {rule}:$", result.stdout + result.stderr, re.MULTILINE))


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    work = _copy_workflow(tmp_path_factory.mktemp("incomplete") / "pcss")
    result = _snakemake(work)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    assert all((work / _table(t)).is_file() for t in TILES)
    return work


def test_a_marker_for_a_job_after_the_checkpoint_is_not_looked_at(work):
    marker = _plant(work, _part("1_0"))
    result = _snakemake(work, "-n")
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Nothing to be done" in result.stdout + result.stderr
    assert marker.is_file()                     # it stays
    marker.unlink()
    # The same marker before the checkpoint (the scene), and for the manifest (in the first DAG):
    # their jobs are rerun.
    for output, rule in (("results/raw/synthetic_als", "synthetic_scene"), (TARGET, "feature_set")):
        marker = _plant(work, output)
        result = _snakemake(work, "-n")
        assert result.returncode == 0, result.stderr[-3000:]
        assert _jobs(result, rule) == 1 and "forced" in result.stdout, result.stdout[-3000:]
        marker.unlink()


def _descendants(pid: int) -> list[int]:
    children = []
    for task in Path(f"/proc/{pid}/task").glob("*/children"):    # every thread's children
        try:
            children += [int(c) for c in task.read_text().split()]
        except OSError:
            pass
    return children + [d for c in children for d in _descendants(c)]


def _feature_job(pid: int) -> list[int]:
    """The processes below ``pid`` that run the features script."""
    def runs_it(p: int) -> bool:
        try:
            return b"features.py" in Path(f"/proc/{p}/cmdline").read_bytes()
        except OSError:
            return False
    return [p for p in _descendants(pid) if runs_it(p)]


def _wait_gone(pids: list[int], timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while any(Path(f"/proc/{p}").exists() for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs /proc to find the job's process")
def test_sigkill_of_snakemake_during_a_feature_job_leaves_a_complete_table_taken_as_done(work):
    for t in TILES:
        shutil.rmtree(work / _part(t))
    (work / TARGET).unlink()
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(_command(cores=1), cwd=work, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    markers = {t: _marker(work, _part(t)) for t in TILES}
    deadline = time.monotonic() + 120
    running, jobs = [], []
    while time.monotonic() < deadline and proc.poll() is None:
        running = [t for t, m in markers.items() if m.is_file()]
        jobs = _feature_job(proc.pid) if running else []
        if jobs:
            break
        time.sleep(0.02)
    assert len(running) == 1 and jobs, "no feature job seen running"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    _wait_gone(jobs)                              # the job's process goes on to the end
    killed = running[0]
    assert (work / _table(killed)).is_file() and markers[killed].is_file()
    mtime = (work / _table(killed)).stat().st_mtime_ns

    assert _snakemake(work, "--unlock").returncode == 0
    result = _snakemake(work)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    assert _jobs(result, "features") == 1         # only the tile whose table was missing
    assert (work / _table(killed)).stat().st_mtime_ns == mtime
    assert markers[killed].is_file()              # and the marker stays
    markers[killed].unlink()


def test_a_table_computed_for_another_tile_stops_the_run_at_the_manifest(work):
    stale, other = work / _table("0_0"), work / _table("1_0")
    before = {p: p.read_bytes() for p in (other, *(work / "results" / "tiles").rglob("*.parquet"))}
    # 0_0's part folder written anew, holding 1_0's table under 0_0's name (newer than the
    # manifest; a table replaced inside the folder leaves the folder's time as it was, and the
    # readers downstream refuse it when they read it)
    fresh = stale.parent.with_name("fresh")
    fresh.mkdir()
    shutil.copyfile(other, fresh / stale.name)
    shutil.rmtree(stale.parent)
    fresh.rename(stale.parent)
    result = _snakemake(work)
    assert result.returncode != 0
    log = result.stdout + result.stderr
    assert (f"{_table('0_0')}: feature table of tile results/tiles/synthetic_als/train/0_0.parquet: "
            "it was computed for tile 1_0.parquet, not 0_0.parquet; delete the feature table and rerun "
            "(in the workflow, delete the part folder that holds it") in log
    assert _jobs(result, "features") == 0 and _jobs(result, "feature_set") == 1
    assert {p: p.read_bytes() for p in before} == before          # nothing else lost
    assert stale.is_file()

    shutil.rmtree(stale.parent)                   # what the message says to do
    result = _snakemake(work)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    assert _jobs(result, "features") == 1 and (work / TARGET).is_file()
