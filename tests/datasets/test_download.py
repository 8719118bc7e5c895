"""Downloads and extraction against a loopback HTTP server that can drop connections.

The server (127.0.0.1, started here) honours HTTP Range, can cut the first response to a path
after N bytes, can ignore Range, and records every request, so resume, retry and "nothing was
fetched" are observed rather than assumed.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import os
import re
import socket
import stat
import tarfile
import threading
import zipfile
from email.utils import formatdate
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from unittest.mock import ANY

import numpy as np
import pytest

from pcss.datasets.download import (EXTRACTING_PREFIX, ChecksumLock, _save_validator, archive, fetch,
                                    fetch_archive, raw_files, verify_file)
from pcss.datasets.extract import archive_format, extract
from pcss.datasets.registry import load_dataset
from pcss.errors import ArchiveError, ConfigError, DownloadError

FAST = {"attempts": 3, "backoff_s": 0.01, "timeout_s": 5, "progress": False}


class _Handler(BaseHTTPRequestHandler):
    def log_message(self, *args):  # keep the test output clean
        pass

    def do_GET(self):
        server = self.server
        server.requests.append((self.path, self.headers.get("Range")))
        server.if_ranges.append(self.headers.get("If-Range"))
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
        if not wanted or self.server.ignore_range or not self._if_range_holds(body):
            self._respond(200, body)
            return 0
        start = int(wanted.removeprefix("bytes=").split("-")[0])
        if start >= len(body):
            self._respond(416, body)
            self.send_header("Content-Range", f"bytes */{len(body)}")
            self.send_header("Content-Length", "0")
            self.end_headers()
            return None
        self._respond(206, body)
        self.send_header("Content-Range", f"bytes {start}-{len(body) - 1}/{len(body)}")
        return start

    def _respond(self, status: int, body: bytes) -> None:
        self.send_response(status)
        for name, value in _validators(self.server, body).items():
            self.send_header(name, value)

    def _if_range_holds(self, body: bytes) -> bool:
        """RFC 9110: a range is served only if If-Range (when sent) names the current object."""
        sent = self.headers.get("If-Range")
        if sent is None or self.server.ignore_if_range:
            return True
        return not sent.startswith("W/") and sent in _validators(self.server, body).values()


def _validators(server, body: bytes) -> dict[str, str]:
    """The validators `server.validators` names, derived from the body so a new file has new ones."""
    digest = _sha(body)
    seconds = 1_600_000_000 + int(digest[:6], 16)
    etag = f'"{digest[:16]}"'
    values = {"ETag": etag, "Weak-ETag": f"W/{etag}", "Last-Modified": formatdate(seconds, usegmt=True)}
    return {"ETag" if name == "Weak-ETag" else name: values[name] for name in server.validators}


@pytest.fixture
def server():
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), _Handler)
    httpd.files, httpd.drop_first, httpd.requests, httpd.if_ranges = {}, {}, [], []
    httpd.ignore_range = httpd.ignore_if_range = False
    httpd.validators = ("ETag", "Last-Modified")  # or "Weak-ETag" for a W/ ETag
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


def _interrupted(server, tmp_path, path: str, data: bytes, cut: int) -> Path:
    """An earlier run that received `cut` bytes of `data` and gave up: its .part is kept."""
    server.files[path], server.drop_first[path] = data, cut
    target = tmp_path / path.lstrip("/")
    with pytest.raises(DownloadError, match="gave up after 1 attempts; the .* bytes received are kept"):
        fetch(server.url + path, target, **{**FAST, "attempts": 1})
    assert target.with_name(target.name + ".part").stat().st_size == cut
    return target


def test_a_partial_file_left_by_an_earlier_run_is_resumed_with_if_range(server, tmp_path):
    data = _payload(200_000)
    target = _interrupted(server, tmp_path, "/f.tar", data, 70_000)
    fetch(server.url + "/f.tar", target, **FAST)  # a later run: the validator came from the file beside the part
    assert target.read_bytes() == data
    assert server.requests == [("/f.tar", None), ("/f.tar", "bytes=70000-")]
    assert server.if_ranges[1] == _validators(server, data)["ETag"]
    assert sorted(os.listdir(tmp_path)) == ["f.tar"]  # no .part, no validator file left


def test_a_file_that_changed_between_tries_is_downloaded_again_whole(server, tmp_path):
    old, new = _payload(100_000), _payload(100_001)[1:]
    target = _interrupted(server, tmp_path, "/f.zip", old, 50_000)
    server.files["/f.zip"] = new  # the server's file changed between the two tries
    lock = ChecksumLock(tmp_path / "checksums.lock")
    assert fetch(server.url + "/f.zip", target, lock=lock, **FAST) == _sha(new)
    assert target.read_bytes() == new  # not 50,000 bytes of each
    assert lock.get(target) == _sha(new)
    assert server.requests[1] == ("/f.zip", "bytes=50000-") and len(server.requests) == 2  # answered 200


def test_a_server_that_ignores_if_range_is_caught_by_its_validator(server, tmp_path):
    old, new = _payload(100_000), _payload(100_001)[1:]
    target = _interrupted(server, tmp_path, "/f.zip", old, 50_000)
    server.files["/f.zip"], server.ignore_if_range = new, True  # a 206 of the new file
    fetch(server.url + "/f.zip", target, lock=ChecksumLock(tmp_path / "checksums.lock"), **FAST)
    assert target.read_bytes() == new
    assert server.requests == [("/f.zip", None), ("/f.zip", "bytes=50000-"), ("/f.zip", None)]


def test_a_server_without_etag_or_last_modified_is_never_resumed(server, tmp_path):
    data = _payload(100_000)
    server.files["/f.zip"], server.drop_first["/f.zip"], server.validators = data, 30_000, ()
    target = tmp_path / "f.zip"
    fetch(server.url + "/f.zip", target, **FAST)
    assert target.read_bytes() == data
    assert server.requests == [("/f.zip", None), ("/f.zip", None)]  # the retry starts from zero


@pytest.mark.parametrize("validators, if_range", [(("Weak-ETag", "Last-Modified"), "Last-Modified"),
                                                  (("Weak-ETag",), None)])
def test_a_weak_etag_is_not_used_for_if_range(server, tmp_path, validators, if_range):
    data = _payload(100_000)
    server.files["/f.zip"], server.drop_first["/f.zip"], server.validators = data, 30_000, validators
    target = tmp_path / "f.zip"
    fetch(server.url + "/f.zip", target, **FAST)
    assert target.read_bytes() == data
    if if_range is None:  # nothing identifies the object: no resume
        assert server.requests == [("/f.zip", None), ("/f.zip", None)]
    else:
        assert server.requests[1] == ("/f.zip", "bytes=30000-")
        assert server.if_ranges[1] == _validators(server, data)[if_range]


def test_the_provenance_of_an_unpublished_checksum_says_it_was_not_verified(server, tmp_path, caplog):
    data = _payload(5000)
    server.files["/a.zip"] = data
    lock = ChecksumLock(tmp_path / "checksums.lock")
    target = tmp_path / "downloads" / "a.zip"
    with caplog.at_level("INFO", logger="pcss.datasets.download"):
        fetch(server.url + "/a.zip", target, lock=lock, **FAST)
    record = lock.provenance(target)
    assert record.pop("recorded_at")
    assert record == {"sha256": _sha(data), "size": 5000, "url": server.url + "/a.zip",
                      "etag": _validators(server, data)["ETag"],
                      "last_modified": _validators(server, data)["Last-Modified"],
                      "verified_against_published": False}
    assert json.loads((tmp_path / "checksums.provenance.json").read_text()) == {"downloads/a.zip": {**record, "recorded_at": ANY}}
    assert "not verified against a published value" in caplog.text
    # With a published sha256 the same record says it was verified.
    fetch(server.url + "/a.zip", tmp_path / "downloads" / "b.zip", sha256=_sha(data), lock=lock, **FAST)
    assert lock.provenance(tmp_path / "downloads" / "b.zip")["verified_against_published"] is True


def test_a_server_that_answers_a_range_with_200_restarts_the_file(server, tmp_path):
    data = _payload(100_000)
    server.files["/f.zip"], server.drop_first["/f.zip"], server.ignore_range = data, 40_000, True
    target = tmp_path / "f.zip"
    fetch(server.url + "/f.zip", target, **FAST)
    assert target.read_bytes() == data
    assert server.requests == [("/f.zip", None), ("/f.zip", "bytes=40000-")]  # the 200 is written from zero


def _resumable(server, target: Path, data: bytes, held: bytes) -> None:
    """A part holding `held`, tied to the server's current object (as an earlier run leaves it)."""
    part = target.with_name(target.name + ".part")
    part.write_bytes(held)
    _save_validator(part, server.url + "/" + target.name, _validators(server, data))


def test_a_complete_partial_file_is_accepted_on_416(server, tmp_path):
    data = _payload(10_000)
    server.files["/f.zip"] = data
    target = tmp_path / "f.zip"
    _resumable(server, target, data, data)
    fetch(server.url + "/f.zip", target, sha256=_sha(data), **FAST)
    assert target.read_bytes() == data
    assert server.requests == [("/f.zip", "bytes=10000-")]


def test_a_416_for_another_object_restarts_the_file(server, tmp_path):
    old, new = _payload(10_000), _payload(10_001)[1:]
    server.files["/f.zip"], server.ignore_if_range = new, True
    target = tmp_path / "f.zip"
    _resumable(server, target, old, old)
    fetch(server.url + "/f.zip", target, **FAST)
    assert target.read_bytes() == new
    assert server.requests == [("/f.zip", "bytes=10000-"), ("/f.zip", None)]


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
    _resumable(server, target, data, b"x" * 1000)  # same validator, wrong bytes (a damaged disk)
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


# ---------------------------------------------------------------------------------------------
# extraction: size limits, links, name clashes


def _nothing_extracted(tmp_path: Path, raw: Path, before: list[str]) -> None:
    assert sorted(os.listdir(raw)) == before
    assert not list(tmp_path.glob(".extract-*"))  # the staging folder is gone


def test_a_zip_bomb_is_refused_by_its_declared_sizes_before_anything_is_written(tmp_path):
    path = tmp_path / "bomb.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf, zf.open("zeros.bin", "w") as out:
        for _ in range(200):
            out.write(bytes(1 << 20))  # 200 MiB of zeros in about 200 KB
    written = []
    raw = tmp_path / "raw"
    with pytest.raises(ArchiveError, match=r"bomb\.zip: member 'zeros\.bin': the declared sizes reach "
                                           r"209,715,200 bytes, over the limit .*extraction\.max_ratio 100"):
        extract(path, raw, progress=written.append)  # the default limits
    assert written == []
    _nothing_extracted(tmp_path, raw, [])


def test_the_bytes_actually_written_are_counted_so_a_lying_size_stops_at_the_limit(tmp_path):
    path = tmp_path / "EVAL.pts.gz"  # a gzip declares no size: only the stream tells
    path.write_bytes(gzip.compress(bytes(8 << 20)))
    written = []
    with pytest.raises(ArchiveError, match=r"EVAL\.pts\.gz: member 'EVAL\.pts': more than 1,048,576 bytes "
                                           r"were decompressed.*extraction\.max_bytes"):
        extract(path, tmp_path / "raw", progress=written.append, max_bytes=1 << 20)
    assert sum(written) <= 1 << 20  # stopped before the limit was written, not after
    _nothing_extracted(tmp_path, tmp_path / "raw", [])


def test_the_limits_are_keyword_arguments_and_name_the_member_over_them(tmp_path):
    path = _zip(tmp_path / "a.zip", {"one.bin": _payload(600), "two.bin": _payload(600)})
    with pytest.raises(ArchiveError, match=r"a\.zip: member 'two\.bin'.*1,200 bytes.*limit of 1,000"):
        extract(path, tmp_path / "raw", max_bytes=1000)
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as tf:
        info = tarfile.TarInfo("zeros.bin")
        info.size = 100 << 20
        tf.addfile(info, io.BytesIO(bytes(info.size)))
    (tmp_path / "z.tar.gz").write_bytes(buffer.getvalue())
    with pytest.raises(ArchiveError, match=r"z\.tar\.gz: member 'zeros\.bin'.*extraction\.max_ratio 10 "):
        extract(tmp_path / "z.tar.gz", tmp_path / "raw", max_ratio=10)
    _nothing_extracted(tmp_path, tmp_path / "raw", [])
    assert extract(tmp_path / "z.tar.gz", tmp_path / "raw", max_ratio=10_000) == ["zeros.bin"]


def test_a_zip_symlink_member_is_refused(tmp_path):
    path = tmp_path / "l.zip"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("fine.txt", b"ok")
        info = zipfile.ZipInfo("link")
        info.create_system, info.external_attr = 3, (stat.S_IFLNK | 0o777) << 16  # as `zip --symlinks` writes it
        zf.writestr(info, "/etc/passwd")
    with pytest.raises(ArchiveError, match=r"l\.zip: member 'link' is a link or device \(a symbolic link\)"):
        extract(path, tmp_path / "raw")
    _nothing_extracted(tmp_path, tmp_path / "raw", [])


@pytest.mark.parametrize("members, problem", [
    (["a", "a/b"], r"member 'a/b' needs a folder a where member 'a' is a file"),
    (["a/b", "a"], r"member 'a/b' needs a folder a where member 'a' is a file"),
    (["d\\x", "d/x"], r"members 'd\\\\x' and 'd/x' both extract to d/x"),
])
def test_members_whose_paths_clash_are_an_error_naming_them(tmp_path, members, problem):
    path = _zip(tmp_path / "c.zip", {name: b"data" for name in members})
    with pytest.raises(ArchiveError, match=r"c\.zip: " + problem):
        extract(path, tmp_path / "raw")
    _nothing_extracted(tmp_path, tmp_path / "raw", [])


@pytest.mark.parametrize("member, in_the_way, kind", [
    ("sub/x.bin", "sub", "a symbolic link"),  # a linked folder would write outside the destination
    ("x.bin", "x.bin", "a symbolic link"),  # a linked file would be replaced
    ("x.bin", "x.bin/", "a folder"),
    ("sub/x.bin", "sub:file", "a file"),
])
def test_what_is_in_the_way_in_the_destination_is_an_error_naming_the_member(tmp_path, member, in_the_way, kind):
    raw, elsewhere = tmp_path / "raw", tmp_path / "elsewhere"
    raw.mkdir()
    elsewhere.mkdir()
    name = in_the_way.rstrip("/").partition(":")[0]
    if kind == "a symbolic link":
        (raw / name).symlink_to(elsewhere if name == "sub" else elsewhere / "target")
    elif kind == "a folder":
        (raw / name).mkdir()
    else:
        (raw / name).write_text("a file")
    path = _zip(tmp_path / "w.zip", {member: b"data"})
    with pytest.raises(ArchiveError, match=rf"w\.zip: member '{member}' needs a (folder|file) at "
                                           rf"{re.escape(str(raw / name))}, but {kind}"):
        extract(path, raw)
    _nothing_extracted(tmp_path, raw, [name])
    assert list(elsewhere.iterdir()) == []  # the link was not followed


def test_a_7z_over_the_limit_or_with_a_link_is_refused(tmp_path):
    py7zr = pytest.importorskip("py7zr")
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "L001.ply").write_bytes(bytes(5000))
    (tmp_path / "src" / "link").symlink_to("L001.ply")
    with py7zr.SevenZipFile(tmp_path / "t.7z", "w") as sz:
        sz.write(tmp_path / "src" / "L001.ply", "L001.ply")
    with pytest.raises(ArchiveError, match=r"t\.7z: member 'L001\.ply'.*limit of 1,000 bytes"):
        extract(tmp_path / "t.7z", tmp_path / "raw", max_bytes=1000)
    with py7zr.SevenZipFile(tmp_path / "l.7z", "w") as sz:
        sz.write(tmp_path / "src" / "link", "link")
    with pytest.raises(ArchiveError, match=r"l\.7z: member 'link' is a link or device \(a link\)"):
        extract(tmp_path / "l.7z", tmp_path / "raw")
    _nothing_extracted(tmp_path, tmp_path / "raw", [])


def test_the_run_config_takes_extraction_limits():
    from pcss.schema import validated

    config = validated("config", {"datasets": {"oakland": {}}, "extraction": {"max_bytes": 10, "max_ratio": 5}},
                       "test config")
    assert config["extraction"] == {"max_bytes": 10, "max_ratio": 5}
    with pytest.raises(ConfigError, match="extraction"):
        validated("config", {"datasets": {"oakland": {}}, "extraction": {"max_size": 10}}, "test config")
