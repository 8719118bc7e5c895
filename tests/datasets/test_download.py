"""Downloads and extraction against a loopback HTTP server that can drop connections.

The server (127.0.0.1, started here) honours HTTP Range, can cut the first response to a path
after N bytes, can ignore Range, and records every request, so resume, retry and "nothing was
fetched" are observed rather than assumed.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import os
import socket
import tarfile
import threading
import zipfile
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest

from pcss.datasets.download import (EXTRACTING_PREFIX, ChecksumLock, archive, fetch, fetch_archive,
                                    raw_files, verify_file)
from pcss.datasets.extract import archive_format, extract
from pcss.datasets.registry import load_dataset
from pcss.errors import ArchiveError, DownloadError

FAST = {"attempts": 3, "backoff_s": 0.01, "timeout_s": 5, "progress": False}


class _Handler(BaseHTTPRequestHandler):
    def log_message(self, *args):  # keep the test output clean
        pass

    def do_GET(self):
        server = self.server
        server.requests.append((self.path, self.headers.get("Range")))
        body = server.files.get(self.path)
        if body is None:
            self.send_error(404, "Not Found")
            return
        start = self._range_start(body)
        if start is None:
            return
        self.send_header("Content-Length", str(len(body) - start))
        self.end_headers()
        cut = server.drop_first.pop(self.path, None)
        if cut is not None:  # send part of the body, then drop the connection
            self.wfile.write(body[start:start + cut])
            self.wfile.flush()
            self.connection.shutdown(socket.SHUT_RDWR)
            self.close_connection = True
            return
        self.wfile.write(body[start:])

    def _range_start(self, body: bytes) -> int | None:
        wanted = self.headers.get("Range")
        if not wanted or self.server.ignore_range:
            self.send_response(200)
            return 0
        start = int(wanted.removeprefix("bytes=").split("-")[0])
        if start >= len(body):
            self.send_response(416)
            self.send_header("Content-Range", f"bytes */{len(body)}")
            self.send_header("Content-Length", "0")
            self.end_headers()
            return None
        self.send_response(206)
        self.send_header("Content-Range", f"bytes {start}-{len(body) - 1}/{len(body)}")
        return start


@pytest.fixture
def server():
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), _Handler)
    httpd.files, httpd.drop_first, httpd.requests, httpd.ignore_range = {}, {}, [], False
    httpd.url = f"http://127.0.0.1:{httpd.server_address[1]}"
    thread = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)
    thread.start()
    yield httpd
    httpd.shutdown()
    httpd.server_close()


def _payload(n: int = 3 * 1024 * 1024 + 123) -> bytes:
    return np.random.default_rng(0).integers(0, 256, n, dtype=np.uint8).tobytes()


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _closed_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


# ---------------------------------------------------------------------------------------------
# fetch


def test_first_download_records_its_checksum_and_later_use_is_verified(server, tmp_path):
    data = _payload(5000)
    server.files["/a.zip"] = data
    lock = ChecksumLock(tmp_path / "checksums.lock")
    target = tmp_path / "downloads" / "a.zip"
    assert fetch(server.url + "/a.zip", target, lock=lock, **FAST) == _sha(data)
    assert target.read_bytes() == data
    assert lock.path.read_text() == f"{_sha(data)}  downloads/a.zip\n"  # sha256sum -c format
    # Later use: the file is verified against the lock, nothing is fetched again.
    server.requests.clear()
    assert fetch(server.url + "/a.zip", target, lock=lock, **FAST) == _sha(data)
    assert server.requests == []
    target.write_bytes(data[:-1] + b"x")
    with pytest.raises(DownloadError, match=r"sha256 mismatch.*recorded in .*checksums.lock"):
        verify_file(target, lock=lock)


def test_an_interrupted_transfer_resumes_and_is_byte_identical(server, tmp_path):
    data = _payload()
    server.files["/big.bin"] = data
    server.drop_first["/big.bin"] = 1_300_000
    target = tmp_path / "big.bin"
    fetch(server.url + "/big.bin", target, sha256=_sha(data), **FAST)
    assert target.read_bytes() == data
    (_, first), (_, second) = server.requests
    assert first is None and second == "bytes=1300000-"
    assert not target.with_name("big.bin.part").exists()


def test_a_partial_file_left_by_an_earlier_run_is_resumed(server, tmp_path):
    data = _payload(200_000)
    server.files["/f.tar"] = data
    target = tmp_path / "f.tar"
    target.with_name("f.tar.part").write_bytes(data[:70_000])
    fetch(server.url + "/f.tar", target, **FAST)
    assert target.read_bytes() == data
    assert server.requests == [("/f.tar", "bytes=70000-")]


def test_a_server_that_ignores_range_restarts_the_file(server, tmp_path):
    data = _payload(100_000)
    server.files["/f.zip"], server.ignore_range = data, True
    target = tmp_path / "f.zip"
    target.with_name("f.zip.part").write_bytes(b"stale bytes of another version")
    fetch(server.url + "/f.zip", target, **FAST)
    assert target.read_bytes() == data


def test_a_complete_partial_file_is_accepted_on_416(server, tmp_path):
    data = _payload(10_000)
    server.files["/f.zip"] = data
    target = tmp_path / "f.zip"
    target.with_name("f.zip.part").write_bytes(data)
    fetch(server.url + "/f.zip", target, sha256=_sha(data), **FAST)
    assert target.read_bytes() == data


def test_a_checksum_mismatch_fails_clearly_and_leaves_no_file(server, tmp_path):
    server.files["/f.zip"] = _payload(10_000)
    target = tmp_path / "f.zip"
    with pytest.raises(DownloadError, match=r"/f.zip: sha256 mismatch: expected 0{64} \(published"
                                            r".*the downloaded file was removed"):
        fetch(server.url + "/f.zip", target, sha256="0" * 64, **FAST)
    assert list(tmp_path.iterdir()) == []


def test_a_resumed_file_that_fails_its_checksum_is_fetched_once_more_whole(server, tmp_path):
    data = _payload(50_000)
    server.files["/f.zip"] = data
    target = tmp_path / "f.zip"
    target.with_name("f.zip.part").write_bytes(b"x" * 1000)  # bytes of another version
    fetch(server.url + "/f.zip", target, sha256=_sha(data), **FAST)
    assert target.read_bytes() == data
    assert server.requests == [("/f.zip", "bytes=1000-"), ("/f.zip", None)]


def test_a_size_mismatch_fails_and_leaves_no_file(server, tmp_path):
    server.files["/f.zip"] = _payload(1000)
    with pytest.raises(DownloadError, match="size mismatch: expected 999 bytes, got 1000"):
        fetch(server.url + "/f.zip", tmp_path / "f.zip", size=999, **FAST)
    assert list(tmp_path.iterdir()) == []


def test_a_404_fails_at_once_naming_the_url(server, tmp_path):
    with pytest.raises(DownloadError, match=r"http://127\.0\.0\.1:\d+/missing.zip: HTTP 404"):
        fetch(server.url + "/missing.zip", tmp_path / "missing.zip", **FAST)
    assert len(server.requests) == 1  # not retried
    assert list(tmp_path.iterdir()) == []


def test_a_refused_connection_is_retried_then_fails_clearly(tmp_path):
    url = f"http://127.0.0.1:{_closed_port()}/a.zip"
    with pytest.raises(DownloadError, match=r"a\.zip: cannot connect: .*refused.*gave up after 3 attempts"):
        fetch(url, tmp_path / "a.zip", **FAST)
    assert list(tmp_path.iterdir()) == []


def test_parallel_jobs_keep_every_lock_entry(tmp_path):
    lock = ChecksumLock(tmp_path / "checksums.lock")
    threads = [threading.Thread(target=lock.record, args=(tmp_path / "downloads" / f"{i}.zip", f"{i:064x}"))
               for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(lock.path.read_text().splitlines()) == 8


# ---------------------------------------------------------------------------------------------
# registry archives


def test_a_registration_dataset_says_what_to_download_from_where_and_where_to_put_it(server, tmp_path):
    ds = load_dataset("vaihingen")
    item = archive(ds, "Vaihingen3D_EVAL_WITH_REF.pts.gz")
    target = tmp_path / "vaihingen" / "downloads" / item.name
    with pytest.raises(DownloadError) as info:
        fetch_archive(ds, item, target, **FAST)
    message = str(info.value)
    assert "dataset vaihingen" in message and "registration" in message
    assert "ftp://ftp.ipi.uni-hannover.de/ISPRS_BENCHMARK_DATASETS/Vaihingen/3DLabeling/" in message
    assert str(target) in message and "datasets_root" in message
    assert not target.exists()


def test_no_known_address_is_a_manual_step_but_a_mirror_serves_it(server, tmp_path):
    ds = load_dataset("toronto3d")
    item = archive(ds, "Toronto_3D.zip")
    target = tmp_path / "Toronto_3D.zip"
    with pytest.raises(DownloadError, match="no direct download address is known"):
        fetch_archive(ds, item, target, **FAST)
    server.files["/toronto3d/Toronto_3D.zip"] = b"zip bytes"
    fetch_archive(ds, item, target, mirror=server.url, **FAST)
    assert target.read_bytes() == b"zip bytes"


def test_a_failed_fetch_names_the_dataset_and_what_to_do_offline(tmp_path):
    ds = load_dataset("oakland")
    item = archive(ds, "training.zip")
    with pytest.raises(DownloadError, match=r"(?s)dataset oakland: could not fetch training.zip: .*refused"
                                            r".*put the file at"):
        fetch_archive(ds, item, tmp_path / "training.zip", mirror=f"http://127.0.0.1:{_closed_port()}", **FAST)


def test_raw_files_are_not_present_while_an_extraction_is_moving_them(tmp_path, monkeypatch):
    monkeypatch.setenv("PCSS_DATASETS_ROOT", str(tmp_path))
    ds = load_dataset("vaihingen")
    raw = tmp_path / "vaihingen" / "raw"
    raw.mkdir(parents=True)
    assert raw_files(ds, "train") is None
    (raw / "Vaihingen3D_Traininig.pts").write_text("1 2 3 4 1 1 5\n")
    assert raw_files(ds, "train") == [raw / "Vaihingen3D_Traininig.pts"]
    (raw / f"{EXTRACTING_PREFIX}x.zip").touch()
    assert raw_files(ds, "train") is None


# ---------------------------------------------------------------------------------------------
# extraction


def _zip(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, payload in members.items():
            zf.writestr(zipfile.ZipInfo(name), payload)
    return path


def test_zip_with_windows_backslashes_extracts_into_folders(tmp_path):
    path = _zip(tmp_path / "training.zip", {"training\\oakland_part3_an_training.xyz_label_conf": b"1 2 3 1004 2\n",
                                            "training\\": b""})
    files = extract(path, tmp_path / "raw")
    assert files == ["training/oakland_part3_an_training.xyz_label_conf"]
    assert (tmp_path / "raw" / "training" / "oakland_part3_an_training.xyz_label_conf").read_bytes() == b"1 2 3 1004 2\n"


def test_anchors_drop_an_unknown_top_folder(tmp_path):
    path = _zip(tmp_path / "a.zip", {"Top/sequences/00/velodyne/000000.bin": b"1", "Top/readme.txt": b"2",
                                     "sequences/01/velodyne/000001.bin": b"3"})
    extract(path, tmp_path / "raw", anchors=["sequences"])
    found = sorted(str(p.relative_to(tmp_path / "raw")) for p in (tmp_path / "raw").rglob("*") if p.is_file())
    assert found == ["Top/readme.txt", "sequences/00/velodyne/000000.bin", "sequences/01/velodyne/000001.bin"]


@pytest.mark.parametrize("name", ["../evil.txt", "/etc/evil.txt", "a/../../evil.txt", "C:\\evil.txt", "..\\evil.txt"])
def test_path_traversal_is_refused_and_nothing_is_written(tmp_path, name):
    path = _zip(tmp_path / "bad.zip", {"fine.txt": b"ok", name: b"evil"})
    with pytest.raises(ArchiveError, match=r"bad\.zip: unsafe member name"):
        extract(path, tmp_path / "out" / "raw")
    assert list((tmp_path / "out").rglob("*")) == [tmp_path / "out" / "raw"]


@pytest.mark.parametrize("damage", ["truncate", "flip"])
def test_a_corrupt_archive_fails_with_its_name_and_leaves_the_destination_alone(tmp_path, damage):
    payload = _payload(300_000)
    path = _zip(tmp_path / "Toronto_3D.zip", {"L001.ply": payload, "L002.ply": payload})
    data = bytearray(path.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    else:  # a bit flip inside the second member's compressed data: CRC / inflate error
        data[len(data) * 3 // 4] ^= 0xFF
    path.write_bytes(bytes(data))
    raw = tmp_path / "raw"
    raw.mkdir()
    (raw / "kept.txt").write_text("already here")
    with pytest.raises(ArchiveError, match=r"Toronto_3D\.zip: corrupt or unreadable zip archive"):
        extract(path, raw)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Toronto_3D.zip", "raw"]  # no temp folder left
    assert [p.name for p in raw.iterdir()] == ["kept.txt"]


def test_tar_gz_and_single_gz_and_plain_files(tmp_path):
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as tf:
        info = tarfile.TarInfo("Rellis-3D/pt_train.lst")
        info.size = 4
        tf.addfile(info, io.BytesIO(b"a b\n"))
    (tmp_path / "split.tar.gz").write_bytes(buffer.getvalue())
    (tmp_path / "EVAL.pts.gz").write_bytes(gzip.compress(b"1 2 3 4 1 1 5\n"))
    (tmp_path / "Train.pts").write_bytes(b"1 2 3 4 1 1 5\n")
    raw = tmp_path / "raw"
    assert extract(tmp_path / "split.tar.gz", raw, anchors=["pt_*.lst"]) == ["pt_train.lst"]
    assert extract(tmp_path / "EVAL.pts.gz", raw) == ["EVAL.pts"]
    assert extract(tmp_path / "Train.pts", raw) == ["Train.pts"]
    assert (raw / "EVAL.pts").read_bytes() == (raw / "Train.pts").read_bytes() == b"1 2 3 4 1 1 5\n"


def test_corrupt_gzip_fails_with_its_name(tmp_path):
    path = tmp_path / "Vaihingen3D_EVAL_WITH_REF.pts.gz"
    path.write_bytes(gzip.compress(_payload(100_000))[:5000])
    with pytest.raises(ArchiveError, match=r"Vaihingen3D_EVAL_WITH_REF\.pts\.gz: corrupt or unreadable gzip"):
        extract(path, tmp_path / "raw")
    assert list((tmp_path / "raw").iterdir()) == []


def test_a_tar_with_a_link_is_refused(tmp_path):
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w") as tf:
        info = tarfile.TarInfo("link")
        info.type, info.linkname = tarfile.SYMTYPE, "/etc/passwd"
        tf.addfile(info)
    (tmp_path / "l.tar").write_bytes(buffer.getvalue())
    with pytest.raises(ArchiveError, match="link or device"):
        extract(tmp_path / "l.tar", tmp_path / "raw")


def test_7z(tmp_path):
    py7zr = pytest.importorskip("py7zr")
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "L001.ply").write_bytes(b"ply data")
    with py7zr.SevenZipFile(tmp_path / "t.7z", "w") as sz:
        sz.write(tmp_path / "src" / "L001.ply", "Toronto_3D/L001.ply")
    assert extract(tmp_path / "t.7z", tmp_path / "raw", anchors=["L00?.ply"]) == ["L001.ply"]
    assert (tmp_path / "raw" / "L001.ply").read_bytes() == b"ply data"
    (tmp_path / "bad.7z").write_bytes((tmp_path / "t.7z").read_bytes()[:20])
    with pytest.raises(ArchiveError, match=r"bad\.7z: corrupt"):
        extract(tmp_path / "bad.7z", tmp_path / "raw")


def test_archive_format_from_name():
    assert [archive_format(n) for n in ["a.zip", "a.TAR.GZ", "a.tgz", "a.pts.gz", "a.7z", "a.pts", "a.tar"]] == \
        ["zip", "tar", "tar", "gz", "7z", "file", "tar"]


def test_extraction_merges_archives_into_one_raw_folder(tmp_path):
    a = _zip(tmp_path / "bins.zip", {"Rellis-3D/00000/os1_cloud_node_kitti_bin/000000.bin": b"b"})
    b = _zip(tmp_path / "labels.zip", {"Rellis-3D/00000/os1_cloud_node_semantickitti_label_id/000000.label": b"l"})
    raw = tmp_path / "raw"
    extract(a, raw, anchors=["0000[0-4]"])
    extract(b, raw, anchors=["0000[0-4]"])
    assert sorted(os.listdir(raw / "00000")) == ["os1_cloud_node_kitti_bin", "os1_cloud_node_semantickitti_label_id"]
