"""The importance document: per-feature importances of one model, one variant.

``{"format": "pcss-importance", "format_version": 1, "run": {...run keys...},
"columns": [...], "features": [...bare feature name of each column...],
"<kind>": {column: value} | {column: {"mean", "std"}}, "ranked_<kind>": [...], ...}``: one
entry per importance kind (Chapter 2: ``impurity`` and ``permutation``), ``null`` where a kind
was not computed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

from pcss.io.atomic import write_json
from pcss.results.run import run_of

FORMAT = "pcss-importance"
FORMAT_VERSION = 1


def importance_document(run: Mapping[str, Any], body: Mapping[str, Any]) -> dict[str, Any]:
    """The document of ``body`` (columns, features and the importances) for ``run``."""
    return {"format": FORMAT, "format_version": FORMAT_VERSION, "run": dict(run), **dict(body)}


def write_importance(path: str | Path, document: Mapping[str, Any]) -> Path:
    run_of(document, str(path))
    return write_json(path, document)


def read_importance(path: str | Path) -> dict[str, Any]:
    """Read an importance document; ValueError naming the file if it is not one."""
    doc = json.loads(Path(path).read_text())
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"{path}: not a pcss importance file")
    if doc.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: importance format version {doc.get('format_version')}, this "
                         f"pcss reads {FORMAT_VERSION}")
    run_of(doc, str(path))
    return doc
