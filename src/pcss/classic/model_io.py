"""Trained classic models on disk: the pipeline plus what is needed to use it on a new cloud.

A model file (``.skops``, format version 2) holds the fitted Pipeline, written with
``skops.io`` (no pickle), and a JSON header: the ordered feature columns it was trained on, the
class names, the neighbourhood spec string(s) those columns need (so that ``pcss predict`` can
compute exactly those features), and free metadata (normalisation, LAS codes, ...). Loading it
executes nothing: skops rebuilds only the types it trusts by default plus the few that
``TRUSTED`` lists (the trees, the MLP's optimiser, KNN's search trees), and any other type in a
file is refused, naming the file and the type, before anything is built. Version 1 files
(joblib pickles, which run code when loaded) are refused without being opened as pickles.
"""

from __future__ import annotations

import errno
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import skops.io

from pcss.features.columns import radius_spec, split_column
from pcss.io.atomic import atomic_path, json_safe

FORMAT = "pcss-classic-model"
FORMAT_VERSION = 2
SUFFIX = ".skops"
# Types of the eight classifiers that skops does not trust by default; nothing else is built.
TRUSTED = (
    "sklearn.tree._tree.Tree",
    "sklearn.neural_network._stochastic_optimizers.AdamOptimizer",
    "sklearn.neural_network._stochastic_optimizers.SGDOptimizer",
    "sklearn.neighbors._kd_tree.KDTree",
    "sklearn.neighbors._ball_tree.BallTree",
    "sklearn.metrics._dist_metrics.EuclideanDistance64",
    "sklearn.metrics._dist_metrics.ManhattanDistance64",
    "sklearn.metrics._dist_metrics.MinkowskiDistance64",
)


@dataclass
class SavedModel:
    """What ``load_model`` returns."""

    pipeline: Any
    feature_columns: list[str]
    class_names: list[str]
    neighbourhoods: list[str]
    features: list[str]
    metadata: dict[str, Any] = field(default_factory=dict)
    pcss_version: str | None = None


def save_model(path: str | Path, model, feature_columns: Sequence[str], class_names: Sequence[str],
               metadata: Mapping[str, Any] | None = None, *,
               neighbourhoods: Sequence[str] | str | None = None) -> Path:
    """Write the model atomically; returns the path."""
    import pcss

    columns = [str(c) for c in feature_columns]
    n_in = getattr(model, "n_features_in_", None)
    if n_in is not None and n_in != len(columns):
        raise ValueError(f"model was fitted on {n_in} features, {len(columns)} column names given")
    if isinstance(neighbourhoods, str):
        neighbourhoods = [neighbourhoods]
    nbhd = list(neighbourhoods) if neighbourhoods is not None else radius_spec(columns)
    header = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "pcss_version": pcss.__version__,
        "feature_columns": columns, "class_names": [str(c) for c in class_names],
        "neighbourhoods": nbhd, "features": list(dict.fromkeys(split_column(c)[0] for c in columns)),
        "metadata": json_safe(dict(metadata or {})),
    }
    doc = {"header": json.dumps(header, allow_nan=False), "pipeline": model}
    path = Path(path)
    with atomic_path(path) as tmp:
        skops.io.dump(doc, tmp, compression=zipfile.ZIP_DEFLATED)
    return path


def load_model(path: str | Path) -> SavedModel:
    """Read a model written by ``save_model``; ValueError naming the file if it is not one.
    Nothing in the file is executed (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(errno.ENOENT, "no such model file", str(path))
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path}: not a readable model file (pcss model files are skops archives, "
                         f"format {FORMAT_VERSION}; older joblib files are not opened, as loading "
                         "them could run code: train the model again)")
    try:
        untrusted = skops.io.get_untrusted_types(file=path)
    except Exception as exc:   # a zip that is not a skops archive: its schema does not parse
        raise ValueError(f"{path}: not a readable model file ({type(exc).__name__}: "
                         f"{str(exc)[:120]})") from None
    refused = sorted(set(untrusted) - set(TRUSTED))
    if refused:
        raise ValueError(f"{path}: refused: the file holds types pcss does not trust {refused}")
    try:
        doc = skops.io.load(path, trusted=list(untrusted))
        header = json.loads(doc["header"])
    except Exception as exc:   # a damaged archive
        raise ValueError(f"{path}: not a readable model file ({type(exc).__name__}: "
                         f"{str(exc)[:120]})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ValueError(f"{path}: not a pcss classic model file")
    if header.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: model format version {header.get('format_version')}, this pcss "
                         f"reads {FORMAT_VERSION}")
    return SavedModel(doc["pipeline"], header["feature_columns"], header["class_names"],
                      header["neighbourhoods"], header["features"], header.get("metadata", {}),
                      header.get("pcss_version"))
