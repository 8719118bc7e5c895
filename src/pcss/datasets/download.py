"""Fetching a dataset's archives: HTTP Range resume, retries with back-off, progress, sha256.

A transfer writes ``<target>.part`` and renames it onto ``<target>`` only after the size and the
checksum passed, so a failed or partial transfer never leaves a file a later step would take as
complete; the ``.part`` file is kept after a network failure so the next try resumes it, and
removed after a checksum failure (its bytes are wrong).

Resume continues only the same object: the first response's strong ETag (else its Last-Modified)
is kept in ``<target>.part.json`` and sent as ``If-Range``; a 206 is used only when it carries
that same validator, anything else (a 200, another validator, no validator at all) starts the
file again from zero. So a server whose file changed between tries never yields a file spliced
from two versions, even without a published checksum.

Checksums: a sha256 published in the registry (``source.archives[].sha256``) wins; where none is
published (every thesis dataset, so far) the first successful download records one in the
dataset's lock file and every later use is verified against it. The lock file is
``<datasets_root>/<name>/checksums.lock`` in ``sha256sum`` format (``<hex>  downloads/<archive>``),
so ``sha256sum -c checksums.lock`` run in that folder checks the archives by hand too; it sits
outside ``downloads/`` so deleting the (large) archives keeps the record. Beside it,
``checksums.provenance.json`` says per file where the hash came from: sha256, size, URL, ETag,
Last-Modified and ``verified_against_published`` (false: the hash is only what was received).
Copy a recorded line's hex into the registry's ``sha256`` to pin it for every machine.

The registry side (which archives, from where, whether a person must fetch them) is here too:
`archives`, `resolve_url`, `manual_reason`, `fetch_archive`. Nothing here knows Snakemake.
"""

from __future__ import annotations

import fcntl
import hashlib
import http.client
import json
import logging
import os
import socket
import time
import urllib.error
import urllib.parse
import urllib.request
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterator, Mapping

from tqdm import tqdm

from pcss.datasets.registry import Dataset
from pcss.errors import ConfigError, DownloadError
from pcss.io.atomic import write_json

log = logging.getLogger(__name__)

CHUNK_BYTES = 1 << 20
# HTTP statuses worth another try (the server may recover); every other error status is final.
RETRY_STATUSES = {408, 425, 429, 500, 502, 503, 504}
# Marks a raw folder whose extraction is being moved into place (see pcss.datasets.extract).
EXTRACTING_PREFIX = ".pcss-extracting-"


class _Retry(Exception):
    """A transient failure: the attempt may be repeated (resuming what was received)."""


@dataclass(frozen=True)
class Archive:
    """One file a dataset is distributed as (registry ``source.archives`` entry)."""

    name: str
    url: str = "unknown"
    sha256: str | None = None
    size: int | None = None
    extract_to: str = ""
    anchors: tuple[str, ...] = ()
    note: str = ""

    @classmethod
    def from_spec(cls, spec: dict[str, Any]) -> "Archive":
        sha, size = spec.get("sha256", "unknown"), spec.get("size", "unknown")
        return cls(name=spec["name"], url=spec.get("url", "unknown"),
                   sha256=None if sha == "unknown" else sha.lower(),
                   size=None if size == "unknown" else int(size),
                   extract_to=spec.get("extract_to", ""), anchors=tuple(spec.get("anchors") or ()),
                   note=spec.get("note", ""))


def archives(ds: Dataset) -> list[Archive]:
    return [Archive.from_spec(spec) for spec in (ds.raw.get("source", {}).get("archives") or [])]


def archive(ds: Dataset, name: str) -> Archive:
    for item in archives(ds):
        if item.name == name:
            return item
    known = [a.name for a in archives(ds)]
    raise ConfigError(f"dataset {ds.name}: no archive {name!r} in source/archives; known: {known}")


def resolve_url(ds: Dataset, item: Archive, mirror: str | None = None) -> str | None:
    """Where to fetch `item`: ``<mirror>/<dataset>/<name>`` with a mirror, else its own URL.

    A mirror is addressed by dataset and archive name rather than by rewriting hosts, because
    most thesis archives have no known URL (only a name) and a group's copy is kept by name.
    """
    if mirror:
        return f"{mirror.rstrip('/')}/{ds.name}/{urllib.parse.quote(item.name)}"
    return None if item.url == "unknown" else item.url


def manual_reason(ds: Dataset, item: Archive, mirror: str | None = None) -> str | None:
    """Why a person must fetch `item` (None when the workflow can)."""
    if mirror:
        return None
    if ds.raw.get("source", {}).get("registration") is True:
        return "it needs registration"
    if item.url == "unknown":
        return "no direct download address is known"
    return None


def raw_files(ds: Dataset, split: str) -> list[Path] | None:
    """The split's raw files when all are present and no extraction is under way, else None."""
    root = ds.root
    if root.is_dir() and any(root.glob(EXTRACTING_PREFIX + "*")):
        return None
    try:
        files = ds.split_files(split, must_exist=True)
    except ConfigError:
        return None
    return files if files and all(p.is_file() for p in files) else None


# ---------------------------------------------------------------------------------------------
# lock file


class ChecksumLock:
    """sha256 per file, in ``sha256sum`` format, paths relative to the lock file's folder.

    Each entry's provenance (where the hash came from) is kept in `provenance_path`, a JSON map
    with the same keys, so the lock itself stays readable by ``sha256sum -c``.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.provenance_path = self.path.with_name(self.path.stem + ".provenance.json")

    def _key(self, file: Path) -> str:
        return os.path.relpath(Path(file).absolute(), self.path.parent.absolute())

    def _entries(self) -> dict[str, str]:
        if not self.path.is_file():
            return {}
        entries = {}
        for line in self.path.read_text().splitlines():
            digest, _, name = line.strip().partition("  ")
            if digest and name:
                entries[name] = digest.lower()
        return entries

    def get(self, file: Path) -> str | None:
        return self._entries().get(self._key(file))

    def provenance(self, file: Path) -> dict | None:
        return self._provenance().get(self._key(file))

    def _provenance(self) -> dict[str, dict]:
        try:
            return json.loads(self.provenance_path.read_text())
        except (OSError, ValueError):
            return {}

    def record(self, file: Path, digest: str, provenance: Mapping[str, Any] | None = None) -> None:
        """Add or replace one entry; parallel download jobs are serialised by a folder lock."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        key = self._key(file)
        with _folder_lock(self.path.parent):
            entries = {**self._entries(), key: digest}
            text = "".join(f"{d}  {n}\n" for n, d in sorted(entries.items()))
            tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
            tmp.write_text(text)
            os.replace(tmp, self.path)
            if provenance is not None:
                write_json(self.provenance_path, {**self._provenance(), key: dict(provenance)})


@contextmanager
def _folder_lock(folder: Path) -> Iterator[None]:
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(CHUNK_BYTES), b""):
            digest.update(block)
    return digest.hexdigest()


def verification(sha256: str | None) -> str:
    """How far a file's hash can be trusted, for log lines and error messages."""
    if sha256:
        return "verified against the sha256 published in the registry"
    return "not verified against a published value (none is published): only recorded as received"


def provenance_record(path: Path, digest: str, published: bool, url: str | None = None,
                      validator: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """What the provenance file keeps for one file."""
    validator = validator or {}
    return {"sha256": digest, "size": path.stat().st_size, "url": url,
            "etag": validator.get("etag"), "last_modified": validator.get("last_modified"),
            "verified_against_published": published,
            "recorded_at": datetime.now(timezone.utc).isoformat(timespec="seconds")}


def verify_file(path: str | Path, sha256: str | None = None, size: int | None = None,
                lock: ChecksumLock | None = None) -> str:
    """Check an existing file against the published sha256 (else the lock's), recording it if new."""
    path = Path(path)
    recorded = lock.get(path) if lock else None
    actual = _checked(path, sha256 or recorded, size, str(path), _origin(sha256, lock))
    if lock is not None and recorded != actual:
        # A file put in place by hand: its origin is unknown, so no URL or validator.
        lock.record(path, actual, provenance_record(path, actual, bool(sha256)))
        log.info("%s: sha256 %s recorded in %s, %s", path, actual, lock.path, verification(sha256))
    return actual


def _origin(sha256: str | None, lock: ChecksumLock | None) -> str:
    return "published in the registry" if sha256 else f"recorded in {lock.path if lock else '?'}"


def _checked(path: Path, want: str | None, size: int | None, where: str, origin: str) -> str:
    got_size = path.stat().st_size
    if size is not None and got_size != size:
        raise DownloadError(f"{where}: size mismatch: expected {size} bytes, got {got_size}")
    actual = sha256_file(path)
    if want is not None and actual != want:
        raise DownloadError(f"{where}: sha256 mismatch: expected {want} ({origin}), got {actual}")
    return actual


# ---------------------------------------------------------------------------------------------
# transfer


def fetch(url: str, target: str | Path, *, sha256: str | None = None, size: int | None = None,
          lock: ChecksumLock | None = None, attempts: int = 5, backoff_s: float = 1.0,
          timeout_s: float = 60.0, progress: bool = True) -> str:
    """Download `url` to `target` (resuming ``target.part``), verify it, return its sha256.

    An existing `target` is only verified. Transient failures (refused or dropped connections,
    timeouts, HTTP 5xx/429) are retried `attempts` times with back-off ``backoff_s * 2**k``;
    other HTTP errors (404, 403...) fail at once. Every failure is a DownloadError naming the URL.
    """
    target = Path(target)
    if target.is_file():
        return verify_file(target, sha256, size, lock)
    want = sha256 or (lock.get(target) if lock else None)
    origin = _origin(sha256, lock)
    target.parent.mkdir(parents=True, exist_ok=True)
    part = target.with_name(target.name + ".part")
    resumed = part.is_file() and part.stat().st_size > 0
    resumed |= _transfer(url, part, attempts, backoff_s, timeout_s, progress)
    try:
        actual = _verified_part(part, want, size, url, origin)
    except DownloadError:
        if not resumed:
            raise
        # A server may reuse a validator for new bytes (or the disk lost some): one clean
        # transfer decides.
        _transfer(url, part, attempts, backoff_s, timeout_s, progress)
        actual = _verified_part(part, want, size, url, origin)
    validator = _load_validator(part, url) or {}
    os.replace(part, target)
    _validator_path(part).unlink(missing_ok=True)
    if lock is not None:
        lock.record(target, actual, provenance_record(target, actual, bool(sha256), url, validator))
    log.info("%s: %d bytes, sha256 %s, %s", url, target.stat().st_size, actual, verification(sha256))
    return actual


def _verified_part(part: Path, want: str | None, size: int | None, url: str, origin: str) -> str:
    try:
        return _checked(part, want, size, url, origin)
    except DownloadError as exc:
        _discard(part)
        raise DownloadError(f"{exc}; the downloaded file was removed") from None


def _transfer(url: str, part: Path, attempts: int, backoff_s: float, timeout_s: float,
              progress: bool) -> bool:
    """Fill `part` from `url`, retrying transient failures; True if a retry resumed bytes."""
    resumed = False
    for attempt in range(1, max(attempts, 1) + 1):
        try:
            _attempt(url, part, timeout_s, progress)
            return resumed
        except _Retry as exc:
            problem = str(exc)
            if attempt < attempts:
                time.sleep(backoff_s * 2 ** (attempt - 1))
                resumed |= _resume_point(url, part)[0] > 0
    if _resume_point(url, part)[0]:
        tail = f"; the {part.stat().st_size} bytes received are kept in {part} for the next try"
    else:  # without a validator the next try starts from zero anyway
        _discard(part)
        tail = ""
    raise DownloadError(f"{url}: {problem} (gave up after {attempts} attempts{tail})")


# ---------------------------------------------------------------------------------------------
# resume: only the same object, identified by the first response's validator


def _validator_path(part: Path) -> Path:
    return part.with_name(part.name + ".json")


def _save_validator(part: Path, url: str, headers: Mapping[str, str]) -> None:
    """Keep the first response's ETag and Last-Modified beside the part, for a later resume."""
    write_json(_validator_path(part), {"url": url, "etag": headers.get("ETag"),
                                       "last_modified": headers.get("Last-Modified")})


def _load_validator(part: Path, url: str) -> dict | None:
    try:
        saved = json.loads(_validator_path(part).read_text())
    except (OSError, ValueError):
        return None
    return saved if isinstance(saved, dict) and saved.get("url") == url else None


def _if_range(validator: Mapping[str, Any]) -> tuple[str, str] | None:
    """(header, value) that identifies the object; a weak ETag cannot be used with If-Range."""
    etag = validator.get("etag")
    if etag and not etag.startswith("W/"):
        return "ETag", etag
    if validator.get("last_modified"):
        return "Last-Modified", validator["last_modified"]
    return None


def _resume_point(url: str, part: Path) -> tuple[int, tuple[str, str] | None]:
    """(offset, validator) to resume from; (0, None) when the part cannot be tied to the object."""
    offset = part.stat().st_size if part.is_file() else 0
    validator = _if_range(_load_validator(part, url) or {})
    return (offset, validator) if offset and validator else (0, None)


def _discard(part: Path) -> None:
    part.unlink(missing_ok=True)
    _validator_path(part).unlink(missing_ok=True)


def _attempt(url: str, part: Path, timeout_s: float, progress: bool) -> None:
    offset, validator = _resume_point(url, part)
    with _request(url, offset, validator, timeout_s) as response:
        outcome = _outcome(response, offset, validator)
        if outcome in ("whole", "continue"):
            start = offset if outcome == "continue" else 0
            if not start:
                _save_validator(part, url, response.headers)
            _receive(response, part, start, progress)
    if outcome == "restart":  # the bytes held belong to another version: start from zero, once
        _discard(part)
        _attempt(url, part, timeout_s, progress)


def _request(url: str, offset: int, validator: tuple[str, str] | None, timeout_s: float) -> Any:
    """The response (a 416 to a resume included: it may mean the part is complete)."""
    headers = {"User-Agent": "pcss-download", "Accept-Encoding": "identity"}
    if offset:
        headers["Range"] = f"bytes={offset}-"
        headers["If-Range"] = validator[1]
    try:
        return urllib.request.urlopen(urllib.request.Request(url, headers=headers), timeout=timeout_s)
    except urllib.error.HTTPError as exc:
        if exc.code == 416 and offset:
            return exc
        if exc.code in RETRY_STATUSES:
            raise _Retry(f"HTTP {exc.code} {exc.reason}") from None
        raise DownloadError(f"{url}: HTTP {exc.code} {exc.reason}") from None
    except urllib.error.URLError as exc:
        raise _Retry(f"cannot connect: {exc.reason}") from None
    except (OSError, http.client.HTTPException) as exc:
        raise _Retry(f"cannot connect: {exc}") from None


def _outcome(response: Any, offset: int, validator: tuple[str, str] | None) -> str:
    """whole (write from zero), continue (append at offset), complete (416: nothing was missing)
    or restart (the server's object is not the one the part came from)."""
    status = getattr(response, "status", None)
    if not offset or status not in (206, 416):
        return "whole"  # a 200 to a resume: the server sends the (possibly new) file whole
    # A server that ignores If-Range still answers a range; its validator tells the versions apart.
    header, value = validator
    if response.headers.get(header) != value:
        return "restart"
    content_range = (response.headers.get("Content-Range") or "").removeprefix("bytes ")
    if status == 416:
        return "complete" if content_range.rpartition("/")[2] == str(offset) else "restart"
    return "continue" if content_range.split("-")[0].strip() == str(offset) else "restart"


def _receive(response: Any, part: Path, start: int, progress: bool) -> None:
    length = response.headers.get("Content-Length")
    expected = int(length) if length and length.isdigit() else None
    received = 0
    bar = tqdm(total=None if expected is None else start + expected, initial=start, unit="B",
               unit_scale=True, unit_divisor=1024, desc=part.name.removesuffix(".part"),
               disable=not progress, mininterval=2)
    try:
        with open(part, "r+b" if start else "wb") as fh:
            fh.seek(start)
            fh.truncate()
            while True:
                block = response.read(CHUNK_BYTES)
                if not block:
                    break
                fh.write(block)
                received += len(block)
                bar.update(len(block))
    except (OSError, http.client.HTTPException, socket.timeout) as exc:
        raise _Retry(f"transfer interrupted after {start + received} bytes ({exc or type(exc).__name__})") from None
    finally:
        bar.close()
    if expected is not None and received < expected:
        raise _Retry(f"connection closed after {start + received} of {start + expected} bytes")


# ---------------------------------------------------------------------------------------------
# one archive of one dataset


def fetch_archive(ds: Dataset, item: Archive, target: str | Path, lock: ChecksumLock | None = None,
                  mirror: str | None = None, **options: Any) -> str:
    """Fetch one registry archive to `target`; errors name the dataset and say what to do."""
    target = Path(target)
    if target.is_file():
        return verify_file(target, item.sha256, item.size, lock)
    reason = manual_reason(ds, item, mirror)
    if reason is not None:
        raise DownloadError(manual_message(ds, item, target, reason))
    url = resolve_url(ds, item, mirror)
    try:
        return fetch(url, target, sha256=item.sha256, size=item.size, lock=lock, **options)
    except DownloadError as exc:
        raise DownloadError(
            f"dataset {ds.name}: could not fetch {item.name}: {exc}\n"
            f"If this machine cannot reach it (offline), put the file at {target} (or its "
            f"extracted contents under {ds.root}) and run again; with --keep-going the other "
            f"datasets' jobs run meanwhile."
        ) from None


def manual_message(ds: Dataset, item: Archive, target: Path, reason: str) -> str:
    """What to download, from where, and where to put it."""
    source = ds.raw.get("source", {})
    size = f", {item.size:,} bytes" if item.size is not None else ""
    origin = item.url if item.url != "unknown" else (source.get("page") or "unknown")
    lines = [
        f"dataset {ds.name}: {item.name} cannot be downloaded by the workflow: {reason}.",
        f"What: {item.name}{size} (licence: {source.get('licence', 'unknown')}).",
        f"From: {origin}",
    ]
    if source.get("instructions"):
        lines.append("How: " + " ".join(str(source["instructions"]).split()))
    lines += [
        f"Where: put it at {target} (the workflow then verifies and extracts it), or put the "
        f"extracted files under {ds.root}.",
        "Data you already have elsewhere: set datasets_root in the config (or PCSS_DATASETS_ROOT) "
        "to the folder holding <dataset>/raw; then nothing is downloaded.",
    ]
    return "\n".join(lines)
