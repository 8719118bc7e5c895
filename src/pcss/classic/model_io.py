"""Trained classic models on disk: the pipeline plus what is needed to use it on a new cloud.

A model file (joblib) holds the fitted Pipeline, the ordered feature columns it was trained on,
the class names, the neighbourhood spec string(s) those columns need (so that ``pcss predict``
can compute exactly those features), and free metadata. Joblib files are pickles: load only
models you made or trust.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from pcss.features.columns import radius_spec, split_column
from pcss.io.atomic import atomic_path

FORMAT = "pcss-classic-model"
FORMAT_VERSION = 1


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
    import joblib

    import pcss

    columns = [str(c) for c in feature_columns]
    n_in = getattr(model, "n_features_in_", None)
    if n_in is not None and n_in != len(columns):
        raise ValueError(f"model was fitted on {n_in} features, {len(columns)} column names given")
    if isinstance(neighbourhoods, str):
        neighbourhoods = [neighbourhoods]
    nbhd = list(neighbourhoods) if neighbourhoods is not None else radius_spec(columns)
    doc = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "pcss_version": pcss.__version__,
        "pipeline": model, "feature_columns": columns,
        "class_names": [str(c) for c in class_names], "neighbourhoods": nbhd,
        "features": list(dict.fromkeys(split_column(c)[0] for c in columns)),
        "metadata": dict(metadata or {}),
    }
    path = Path(path)
    with atomic_path(path) as tmp:
        joblib.dump(doc, tmp, compress=3)
    return path


def load_model(path: str | Path) -> SavedModel:
    """Read a model written by ``save_model``; ValueError naming the file if it is not one."""
    import pickle

    import joblib

    try:
        doc = joblib.load(path)
    except (pickle.UnpicklingError, EOFError, ImportError, AttributeError, IndexError,
            KeyError, TypeError, ValueError) as exc:   # what unpickling a damaged or foreign file raises
        detail = str(exc)[:120] + ("..." if len(str(exc)) > 120 else "")
        raise ValueError(f"{path}: not a readable model file ({type(exc).__name__}: {detail})") from exc
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"{path}: not a pcss classic model file")
    if doc.get("format_version", 0) > FORMAT_VERSION:
        raise ValueError(f"{path}: model format version {doc['format_version']} is newer than "
                         f"this pcss reads ({FORMAT_VERSION})")
    return SavedModel(doc["pipeline"], doc["feature_columns"], doc["class_names"],
                      doc["neighbourhoods"], doc["features"], doc.get("metadata", {}),
                      doc.get("pcss_version"))
