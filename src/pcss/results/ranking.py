"""Ranking documents: feature scores per scorer, and the selections made from them.

- scores: ``{"format": "pcss-scores", "format_version": 1, "scores": {method: {column: score}}}``
  (what ``pcss rank --out`` and the workflow's rank jobs write);
- selection: ``{"format": "pcss-selection", "format_version": 1, "selections": {method:
  {"method", "mode", "selected", "threshold", "ranked": [[column, score], ...]}}}``.

Readers raise CloudFormatError naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

from pcss.errors import CloudFormatError
from pcss.io.atomic import write_json

SCORES_FORMAT = "pcss-scores"
SELECTION_FORMAT = "pcss-selection"
FORMAT_VERSION = 1


def ranked(scores: Mapping[str, float]) -> list[tuple[str, float]]:
    """Columns by descending score; ties by name, so the order never depends on dict order."""
    return sorted(((n, float(s)) for n, s in scores.items()), key=lambda kv: (-kv[1], kv[0]))


def _read(path: str | Path, fmt: str, body: str) -> dict:
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise CloudFormatError(path, f"not a readable {fmt} JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != fmt or not isinstance(doc.get(body), dict):
        raise CloudFormatError(path, f"not a {fmt} document")
    if doc.get("format_version") != FORMAT_VERSION:
        raise CloudFormatError(path, f"{fmt} version {doc.get('format_version')}, this pcss reads "
                                     f"{FORMAT_VERSION}")
    return doc[body]


def write_scores(path: str | Path, scores: Mapping[str, Mapping[str, float]]) -> Path:
    """method -> {column -> score}, as a scores document."""
    body = {m: {c: float(s) for c, s in v.items()} for m, v in scores.items()}
    return write_json(path, {"format": SCORES_FORMAT, "format_version": FORMAT_VERSION,
                             "scores": body}, indent=1)


def read_scores(path: str | Path) -> dict[str, dict[str, float]]:
    body = _read(path, SCORES_FORMAT, "scores")
    if not all(isinstance(v, dict) for v in body.values()):
        raise CloudFormatError(path, "scores: expected method -> {column -> score}")
    return {m: {c: float(s) for c, s in v.items()} for m, v in body.items()}


def write_selections(path: str | Path, selections: Mapping[str, Mapping[str, Any]]) -> Path:
    """method -> selection dict (method, mode, selected, threshold, ranked), as a document."""
    return write_json(path, {"format": SELECTION_FORMAT, "format_version": FORMAT_VERSION,
                             "selections": dict(selections)}, indent=1)


def read_selections(path: str | Path) -> dict[str, dict[str, Any]]:
    body = _read(path, SELECTION_FORMAT, "selections")
    try:
        return {m: {"method": d["method"], "mode": d["mode"], "selected": list(d["selected"]),
                    "threshold": d["threshold"],
                    "ranked": [(n, float(v)) for n, v in d["ranked"]]} for m, d in body.items()}
    except (KeyError, TypeError, ValueError) as exc:
        raise CloudFormatError(path, f"not a readable selection ({exc})") from exc
