"""A clone with nothing beside it: the demo plans its synthetic part and leaves out each absent
real sample with one line; `snakemake samples` fetches them (here from a loopback server)."""

from __future__ import annotations

import hashlib
import subprocess
import sys
import threading
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest
import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ("autzen", "oakland_sample", "rellis3d_sample", "semantickitti_sample")


def _snakemake(cwd: Path, *args: str, env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "snakemake", "--cores", "2", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def alone(tmp_path_factory, clone_alone) -> Path:
    return clone_alone(tmp_path_factory.mktemp("standalone"))


def test_the_demo_plans_its_synthetic_part_and_names_each_absent_sample(alone, env_alone):
    assert not (alone.parent / "shared").exists()
    result = _snakemake(alone, "-n", "--quiet", "rules", env=env_alone)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = [ln for ln in result.stderr.splitlines() if ln.startswith("pcss: sample ")]
    assert len(lines) == len(SAMPLES)
    for name, line in zip(SAMPLES, lines):
        assert line.startswith(f"pcss: sample {name} is absent ("), line
        assert str(alone / "resources" / "samples") in line and "`snakemake samples` fetches it" in line
    planned = result.stdout
    for rule in ("synthetic_scene", "convert", "features", "train_evaluate_classic", "rank", "chapter2_report"):
        assert rule in planned, (rule, planned)
    jobs = _snakemake(alone, "-n", "--quiet", "all", env=env_alone)   # the job list names no sample's output
    assert jobs.returncode == 0 and not any(s in jobs.stdout for s in ("autzen", "oakland_sample"))


class _Quiet(SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture()
def mirror(tmp_path):
    """A loopback server laid out as a mirror: <root>/<dataset>/<path>."""
    root = tmp_path / "mirror"
    root.mkdir()
    server = ThreadingHTTPServer(("127.0.0.1", 0), partial(_Quiet, directory=str(root)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield root, f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()


def _sample_run(tmp: Path, mirror_url: str, dataset_dirs: list[str]) -> Path:
    config = {"datasets": {"autzen": {}}, "mirror": mirror_url, "dataset_dirs": dataset_dirs,
              "download": {"attempts": 1, "backoff_s": 0}}
    (tmp / "config.yaml").write_text(yaml.safe_dump(config))
    return tmp / "config.yaml"


def test_samples_are_fetched_verified_and_a_mismatch_keeps_nothing(mirror, tmp_path, env_alone):
    root, url = mirror
    data = b"LASF" + bytes(range(256)) * 40
    (root / "autzen" / "als").mkdir(parents=True)
    (root / "autzen" / "als" / "autzen_class.las").write_bytes(data)
    env = {**env_alone, "PCSS_SHARED_DATA": str(tmp_path / "samples")}
    target = tmp_path / "samples" / "als" / "autzen_class.las"
    # the built-in entry pins the real file's sha256: the server's bytes differ
    config = _sample_run(tmp_path, url, [])
    bad = _snakemake(tmp_path, "samples", "-s", str(REPO_ROOT / "Snakefile"), "--configfile", str(config),
                     env=env)
    assert bad.returncode != 0
    assert "sample autzen" in bad.stderr and "sha256" in bad.stderr, bad.stderr[-2000:]
    assert not target.exists() and not target.with_name(target.name + ".part").exists()
    # an entry of the user's own (searched first) pinning these bytes: fetched and verified
    entry = yaml.safe_load((REPO_ROOT / "src/pcss/data/datasets/autzen.yaml").read_text())
    entry["sample"]["files"][0]["sha256"] = hashlib.sha256(data).hexdigest()
    (tmp_path / "entries").mkdir()
    (tmp_path / "entries" / "autzen.yaml").write_text(yaml.safe_dump(entry))
    config = _sample_run(tmp_path, url, [str(tmp_path / "entries")])
    good = _snakemake(tmp_path, "samples", "-s", str(REPO_ROOT / "Snakefile"), "--configfile", str(config),
                      env=env)
    assert good.returncode == 0, good.stderr[-2000:]
    assert target.read_bytes() == data
    again = _snakemake(tmp_path, "samples", "-n", "-s", str(REPO_ROOT / "Snakefile"), "--configfile",
                       str(config), env=env)
    assert again.returncode == 0 and "fetch_sample" not in again.stdout   # present: nothing to fetch
