"""Real samples: small labelled files the demo and the tests use where they are present.

A registry entry with a ``sample`` section lists its files (path under the entry's
``location``, the public address pinned to a commit, the sha256). Whether a sample is there is
decided from those files alone, with no network: ``missing_files``. ``fetch_sample`` gets the
missing ones with the acquisition code (resumed, retried, checked against the pinned sha256),
from a ``mirror`` (``<mirror>/<dataset>/<path>``) when one is given. Samples under a
non-commercial licence are only ever fetched from their source, never shipped with pcss.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pcss.datasets.download import fetch
from pcss.datasets.registry import Dataset

FETCH_COMMAND = "snakemake samples"


@dataclass(frozen=True)
class SampleFile:
    path: str      # relative to the dataset's location
    url: str
    sha256: str


def sample_files(ds: Dataset) -> list[SampleFile]:
    """The files of a sample entry ([] for a dataset that is not a sample)."""
    return [SampleFile(f["path"], f["url"], f["sha256"]) for f in (ds.raw.get("sample") or {}).get("files", [])]


def is_sample(ds: Dataset) -> bool:
    return bool(ds.raw.get("sample"))


def sample_paths(ds: Dataset) -> list[Path]:
    """Where the sample's files go: under the entry's location."""
    return [ds.root / f.path for f in sample_files(ds)]


def missing_files(ds: Dataset) -> list[Path]:
    """The sample's files that are not there (the decision reads the file system only)."""
    return [p for p in sample_paths(ds) if not p.is_file()]


def absent_message(ds: Dataset) -> str:
    """One line: which sample is absent, what is left out, how to fetch it."""
    missing = missing_files(ds)
    return (f"pcss: sample {ds.name} is absent ({missing[0]}{' and more' if len(missing) > 1 else ''}): "
            f"its jobs are left out; `{FETCH_COMMAND}` fetches it")


def fetch_sample(ds: Dataset, *, mirror: str | None = None, attempts: int = 5,
                 backoff_s: float = 2.0, timeout_s: float = 60.0, progress: bool = True) -> list[Path]:
    """Fetch every file of a sample that is not there yet; each one verified against its pinned
    sha256 (a file already there is verified too). Returns the sample's paths."""
    out = []
    for item, target in zip(sample_files(ds), sample_paths(ds)):
        url = f"{mirror.rstrip('/')}/{ds.name}/{item.path}" if mirror else item.url
        fetch(url, target, sha256=item.sha256, attempts=attempts, backoff_s=backoff_s,
              timeout_s=timeout_s, progress=progress)
        out.append(target)
    return out
