"""The eight thesis datasets through the real rules: download, verify, extract, convert.

A loopback HTTP server (127.0.0.1, started here) is the `mirror`; it serves tiny archives built
in each dataset's real layout (tests/datasets/archives.py). Snakemake runs the workflow in a
temporary working directory with `datasets_root` in the temporary folder, and the tiles are
checked for their classes, labels and splits. Also: raw files already under `datasets_root`
download nothing, a dataset that cannot be fetched (offline, registration) fails naming itself
while the other datasets still convert, and the thesis config's dry run needs no data.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest
import yaml

from pcss import io
from pcss.datasets.tiling import stitch
from pcss.io.tiles import MANIFEST, tile_paths

REPO_ROOT = Path(__file__).resolve().parents[1]

_spec = importlib.util.spec_from_file_location("thesis_archives", Path(__file__).parent / "datasets" / "archives.py")
archives = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(archives)

THESIS = list(archives.BUILDERS)
SNAKEMAKE = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "--cores", "2"]
FAST_DOWNLOAD = {"attempts": 2, "backoff_s": 0.05, "timeout_s": 10}


class _Handler(SimpleHTTPRequestHandler):
    def log_message(self, *args):
        self.server.requests.append(self.path)


@pytest.fixture(scope="module")
def mirror(tmp_path_factory):
    """(url, folder, expectations, request log) of a loopback server holding every archive."""
    folder = tmp_path_factory.mktemp("mirror")
    expected = archives.build_all(folder)
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Handler, directory=str(folder)))
    httpd.requests = []
    threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True).start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}", folder, expected, httpd.requests
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture(scope="module")
def registry(mirror, tmp_path_factory):
    """A user's registry folder (searched before the built-in entries) replacing two entries
    with the changes that the tiny stand-in archives need.

    SemanticPOSS publishes its zip's size (2,410,727,418 bytes), which the stand-in cannot have;
    Toronto-3D gets the stand-in's sha256 as if published, so the published-checksum path runs.
    """
    _, folder, _, _ = mirror
    out = tmp_path_factory.mktemp("registry")
    for name in ("semanticposs", "toronto3d"):
        shutil.copy(REPO_ROOT / "src" / "pcss" / "data" / "datasets" / f"{name}.yaml", out)
    poss = out / "semanticposs.yaml"
    size = (folder / "semanticposs" / "SemanticPOSS_dataset.zip").stat().st_size
    poss.write_text(poss.read_text().replace("size: 2410727418", f"size: {size}"))
    toronto = out / "toronto3d.yaml"
    digest = hashlib.sha256((folder / "toronto3d" / "Toronto_3D.zip").read_bytes()).hexdigest()
    text = toronto.read_text()
    toronto.write_text(text.replace("      sha256: unknown\n", f"      sha256: {digest}\n", 1))
    return out


def _run(tmp: Path, datasets, registry: Path, mirror_url: str | None, *args: str):
    config = {"datasets_root": str(tmp / "datasets"), "dataset_dirs": [str(registry)],
              "download": FAST_DOWNLOAD, "datasets": {name: {} for name in datasets}}
    if mirror_url:
        config["mirror"] = mirror_url
    (tmp / "config.yaml").write_text(yaml.safe_dump(config))
    env = {k: v for k, v in os.environ.items() if k != "PCSS_DATASETS_ROOT"}
    env["PYTHONUNBUFFERED"] = "1"
    return subprocess.run(SNAKEMAKE + ["--directory", str(tmp / "work"), "--configfile", str(tmp / "config.yaml"),
                                       *args], env=env, capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def fetched(mirror, registry, tmp_path_factory):
    """One workflow run over all eight datasets, fetching from the mirror."""
    url, _, _, _ = mirror
    tmp = tmp_path_factory.mktemp("fetched")
    result = _run(tmp, THESIS, registry, url)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    return tmp


def _cloud(folder: Path, manifest: dict):
    """The split's points: grid tiles stitched by core; frames (each tile one scan) concatenated."""
    if manifest.get("mode") == "frames":
        return io.concat([io.read(path) for path in tile_paths(folder)])
    return stitch(tile_paths(folder))


def _check_tiles(workdir: Path, name: str, expected: dict) -> None:
    for split, want in expected.items():
        folder = workdir / "results" / "tiles" / name / split
        manifest = json.loads((folder / MANIFEST).read_text())
        cloud = _cloud(folder, manifest)
        assert manifest["points"] == cloud.num_rows == want["points"], f"{name}/{split}: point count"
        assert set(np.unique(cloud.column("class").to_numpy()).tolist()) == want["classes"], f"{name}/{split}: classes"
        assert set(np.unique(cloud.column("label").to_numpy()).tolist()) == want["labels"], f"{name}/{split}: labels"


@pytest.mark.slow
@pytest.mark.parametrize("name", THESIS)
def test_each_dataset_is_downloaded_verified_extracted_and_converted(fetched, mirror, name):
    _, folder, expected, _ = mirror
    root = fetched / "datasets" / name
    lock = dict(reversed(line.split("  ")) for line in (root / "checksums.lock").read_text().splitlines())
    for served in sorted((folder / name).iterdir()):
        downloaded = root / "downloads" / served.name
        assert downloaded.read_bytes() == served.read_bytes()
        assert lock[f"downloads/{served.name}"] == hashlib.sha256(served.read_bytes()).hexdigest()
        assert (root / "extracted" / f"{served.name}.json").is_file()
    assert not list(root.rglob("*.part")) and not list(root.rglob(".extract-*"))
    _check_tiles(fetched / "work", name, expected[name])


@pytest.mark.slow
def test_toronto_offset_is_subtracted(fetched):
    cloud = stitch(tile_paths(fetched / "work" / "results" / "tiles" / "toronto3d" / "test"))
    x, y = cloud.column("x").to_numpy(), cloud.column("y").to_numpy()
    assert 0 <= x.min() and x.max() < 100 and 0 <= y.min() and y.max() < 100


@pytest.mark.slow
def test_semanticposs_tests_on_sequence_02_and_trains_on_the_other_five(fetched):
    tiles = fetched / "work" / "results" / "tiles" / "semanticposs"
    ids = {split: sorted(t["id"] for t in json.loads((tiles / split / MANIFEST).read_text())["tiles"])
           for split in ("train", "test")}
    assert ids == {"test": ["02_000001"],
                   "train": ["00_000000", "01_000001", "03_000001", "04_000001", "05_000001"]}


@pytest.mark.slow
def test_rellis3d_scans_of_different_sequences_stay_separate_tiles(fetched):
    manifest = json.loads((fetched / "work" / "results" / "tiles" / "rellis3d" / "train" / MANIFEST).read_text())
    assert len(manifest["tiles"]) == 2


@pytest.mark.slow
def test_a_second_run_has_nothing_to_do(fetched, mirror, registry):
    url, _, _, requests = mirror
    before = len(requests)
    result = _run(fetched, THESIS, registry, url, "-n")
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Nothing to be done" in result.stdout + result.stderr
    assert len(requests) == before


@pytest.mark.slow
def test_datasets_root_with_raw_files_present_downloads_nothing(fetched, mirror, registry, tmp_path):
    url, _, expected, requests = mirror
    for name in THESIS:
        shutil.copytree(fetched / "datasets" / name / "raw", tmp_path / "datasets" / name / "raw")
    before = len(requests)
    plan = _run(tmp_path, THESIS, registry, url, "-n")
    assert plan.returncode == 0, plan.stderr[-3000:]
    assert not re.search(r"^rule (download|extract):", plan.stdout, re.M)
    result = _run(tmp_path, THESIS, registry, url)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-6000:]
    assert len(requests) == before, requests[before:]
    assert not list((tmp_path / "datasets").glob("*/downloads"))
    for name in THESIS:
        _check_tiles(tmp_path / "work", name, expected[name])


def _closed_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.mark.slow
def test_offline_names_the_dataset_and_the_others_still_run(fetched, mirror, registry, tmp_path):
    _, _, expected, _ = mirror
    shutil.copytree(fetched / "datasets" / "dublin_city" / "raw", tmp_path / "datasets" / "dublin_city" / "raw")
    result = _run(tmp_path, ["oakland", "dublin_city"], registry, f"http://127.0.0.1:{_closed_port()}",
                  "--keep-going")
    assert result.returncode != 0
    out = result.stdout + result.stderr
    assert re.search(r"dataset oakland: could not fetch (training|validation|testing)\.zip: .*refused", out), out[-4000:]
    assert "put the file at" in out
    _check_tiles(tmp_path / "work", "dublin_city", expected["dublin_city"])
    assert not list((tmp_path / "datasets" / "oakland").rglob("*.zip"))


@pytest.mark.slow
def test_registration_stops_with_what_to_download_and_the_others_still_run(fetched, mirror, registry, tmp_path):
    _, _, expected, _ = mirror
    shutil.copytree(fetched / "datasets" / "toronto3d" / "raw", tmp_path / "datasets" / "toronto3d" / "raw")
    result = _run(tmp_path, ["vaihingen", "toronto3d"], registry, None, "--keep-going")
    assert result.returncode != 0
    out = result.stdout + result.stderr
    assert "dataset vaihingen: Vaihingen3D_Traininig.pts cannot be downloaded by the workflow: it needs registration" in out
    assert "ftp://ftp.ipi.uni-hannover.de/ISPRS_BENCHMARK_DATASETS/Vaihingen/3DLabeling/Vaihingen3D_Traininig.pts" in out
    assert str(tmp_path / "datasets" / "vaihingen" / "downloads" / "Vaihingen3D_Traininig.pts") in out
    _check_tiles(tmp_path / "work", "toronto3d", expected["toronto3d"])


@pytest.mark.slow
def test_thesis_config_dry_run_lists_the_full_dag_without_data_or_network(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PCSS_DATASETS_ROOT"}
    dead = f"http://127.0.0.1:{_closed_port()}"
    env.update(http_proxy=dead, https_proxy=dead, ftp_proxy=dead, no_proxy="")
    result = subprocess.run(SNAKEMAKE + ["-n", "--directory", str(tmp_path), "--configfile",
                                         str(REPO_ROOT / "config" / "thesis.yaml")],
                            env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    counts = dict(re.findall(r"^(download|extract|convert|summary)\s+(\d+)$", result.stdout, re.M))
    assert counts == {"download": "13", "extract": "13", "convert": "20", "summary": "1"}
    for name in THESIS:
        assert f"results/tiles/{name}/" in result.stdout
    # Chapter 3's grid: 2 datasets x 6 settings x 7 networks (the thesis's six and SqueezeSegV2
    # with its CRF, a variant), and 5 image sets per split
    # (SemanticPOSS's 2 splits, RELLIS-3D's 3)
    chapter3 = dict(re.findall(r"^(range_images|train_range|evaluate_range|chapter3_report)\s+(\d+)$",
                               result.stdout, re.M))
    assert chapter3 == {"range_images": "25", "train_range": "84", "evaluate_range": "84", "chapter3_report": "2"}
    # Chapter 4's RandLA-Net and Superpoint Graph: one model each per subset (Toronto-3D 10,
    # SZTAKI-CityMLS 5, Paris-CARLA-3D 10); SPG's graph of each split it reads (7: train and
    # test, SZTAKI's val too), whose partition jobs come after the conversion checkpoint (their
    # tile groups are known only then)
    chapter4 = dict(re.findall(r"^(train_points|evaluate_points|train_spg|evaluate_spg|superpoint_graph|"
                               r"chapter4_report)\s+(\d+)$", result.stdout, re.M))
    assert chapter4 == {"train_points": "25", "evaluate_points": "25", "train_spg": "25", "evaluate_spg": "25",
                        "superpoint_graph": "7", "chapter4_report": "3"}
    # Chapter 2: one job per (experiment, classifier) trains at its five supports and scores on
    # its test areas (18 experiments x 8 classifiers), in one rule per layout of supports and test
    # areas: 144 jobs where one per model and one per evaluation made 672 + 912 (issue 25)
    # (dict: Snakemake prints its job table twice)
    chapter2 = dict(re.findall(r"^(train_evaluate_classic\w*|train_classic|evaluate_classic)\s+(\d+)$", result.stdout, re.M))
    assert {rule.startswith("train_evaluate_classic") for rule in chapter2} == {True}
    assert sum(map(int, chapter2.values())) == 144, chapter2
    # the importances: one job per shown experiment over its supports (18, were 84); the report:
    # one job per dataset and one for Table 2.9 (4, were 71 tables and figures)
    importance = dict(re.findall(r"^(importance_classic\w*)\s+(\d+)$", result.stdout, re.M))
    assert sum(map(int, importance.values())) == 18, importance
    report = dict(re.findall(r"^(chapter2_\w+)\s+(\d+)$", result.stdout, re.M))
    assert sorted(report) == ["chapter2_report", "chapter2_report_dublin_city",
                              "chapter2_report_oakland", "chapter2_report_vaihingen"], report
    total = re.findall(r"^total\s+(\d+)$", result.stdout, re.M)
    assert total and int(total[0]) == 632, total     # 2,148 before issue 25; 575 before Superpoint Graph
    assert not (tmp_path / "resources").exists()


def test_sztaki_text_reader_is_configured_by_the_registry_entry(tmp_path, monkeypatch):
    """SZTAKI's format is unknown: its entry's column spec and class map are the knobs to turn."""
    from pcss.datasets.convert import convert_split
    from pcss.datasets.registry import load_dataset

    doc = yaml.safe_load((REPO_ROOT / "src" / "pcss" / "data" / "datasets" / "sztaki_citymls.yaml").read_text())
    doc["read"] = {"columns": ["x", "y", "z", "skip", "intensity", "label"], "delimiter": ",", "skip_rows": 1}
    doc["classes"] = {10: "phantom", 20: "ground", 30: "facade"}
    doc["class_maps"]["thesis9"]["map"] = {10: 0, 20: 7, 30: 8}
    entry = tmp_path / "sztaki_citymls.yaml"
    entry.write_text(yaml.safe_dump(doc))
    monkeypatch.setenv("PCSS_DATASETS_ROOT", str(tmp_path / "datasets"))
    part = tmp_path / "datasets" / "sztaki_citymls" / "raw" / "test" / "part6.txt"
    part.parent.mkdir(parents=True)
    part.write_text("x,y,z,id,i,label\n" + "".join(f"{i},{i % 7},1.5,{i},0.5,{lab}\n"
                                                   for i, lab in enumerate([10, 20, 30, 40] * 5)))
    manifest = convert_split(load_dataset(entry), "test", tmp_path / "tiles")
    cloud = stitch(tile_paths(tmp_path / "tiles"))
    assert manifest["points"] == 20
    assert sorted(set(cloud.column("class").to_numpy().tolist())) == [-1, 0, 7, 8]
    assert "skip" not in cloud.column_names and set(cloud.column("intensity").to_numpy().tolist()) == {0.5}


@pytest.mark.parametrize("name", THESIS)
def test_every_thesis_entry_says_how_to_get_its_files(name):
    from pcss.datasets.download import archives as archives_of, manual_reason
    from pcss.datasets.registry import load_dataset

    ds = load_dataset(name)
    items = archives_of(ds)
    assert items, f"{name}: no source/archives"
    manual = [a.name for a in items if manual_reason(ds, a) is not None]
    if manual:
        assert ds.raw["source"].get("instructions"), f"{name}: {manual} need a person but no instructions"
    assert all(manual_reason(ds, a, mirror="http://127.0.0.1:1") is None for a in items)
    # Only Oakland has direct addresses and no registration (DATASETS.md); nothing is invented.
    assert (not manual) == (name == "oakland")
