"""How many threads and how much memory a Chapter 2 job asks for (the workflow's resources)."""

from __future__ import annotations

import functools
import os
from typing import Any, Mapping

from pcss.features.sets import read_feature_manifest

# The classifiers whose jobs get the configured threads (threads.train): the forest's trees
# and KNN's queries run in parallel (n_jobs). The others get one: GaussianNB and the tree are
# single-threaded, and LDA, LR, MLP and the SGD SVM gain nothing from more BLAS threads on 13
# columns (measured on 200,000 x 13 points, 2 cores: LR 1.4 s on one thread, 8.6 s on two;
# LDA, MLP, SGD within 5%), so one-thread jobs run side by side instead.
MULTI_THREADED = frozenset({"rf", "knn"})


def job_threads(classifier: str, configured: int) -> int:
    """Threads of a classifier's jobs: ``configured`` for RF and KNN, 1 for the others
    (see ``MULTI_THREADED``)."""
    return int(configured) if classifier in MULTI_THREADED else 1


# Bytes per training point a fitted model holds, by classifier (a fully grown forest keeps about
# one node per training point per tree; KNN keeps the points), for the jobs' mem_mb.
_MODEL_BYTES_PER_POINT = {"rf": 60.0, "dt": 60.0, "knn": 80.0}


def manifest_data_mb(manifests) -> float:
    """MiB of the feature tables and tiles that feature manifests list (FileNotFoundError while
    they are not there yet, which Snakemake takes as 'ask again later'). Cached per manifest
    and modification time: Snakemake re-evaluates the resources of every waiting job each time
    it schedules."""
    paths = [manifests] if isinstance(manifests, (str, bytes, os.PathLike)) else manifests
    return sum(_manifest_mb(str(m), os.stat(m).st_mtime_ns) for m in paths)


@functools.lru_cache(maxsize=4096)
def _manifest_mb(manifest: str, mtime_ns: int) -> float:
    features, tiles = read_feature_manifest(manifest)
    return sum(os.path.getsize(p) for p in [*features, *tiles]) / 2**20


def job_mem_mb(classifier: str, params: Mapping[str, Any], sample: int | None,
               data_mb: float, attempt: int = 1) -> int:
    """mem_mb of a train / evaluate / importance job: the data it reads (one support's columns
    of the feature tables, decompressed), the model, and 1.5 GB of interpreter and libraries;
    x1.5 per retry."""
    points = sample if sample is not None else data_mb * 2**20 / 300   # ~300 B per point on disk
    trees = int((params or {}).get("n_estimators", 100)) if classifier == "rf" else 1
    model = _MODEL_BYTES_PER_POINT.get(classifier, 0.0) * trees * points / 2**20
    return int((1500 + 0.5 * data_mb + model) * 1.5 ** (attempt - 1))
