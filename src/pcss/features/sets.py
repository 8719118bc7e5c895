"""Feature sets: a split's feature tables for one spec, paired with their tiles by a manifest."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

from pcss.errors import CloudFormatError
from pcss.io.atomic import write_json
from pcss.io.tiles import tile_paths


def write_feature_manifest(tiles_dir: str | Path, feature_paths: Iterable[str | Path],
                           out: str | Path) -> dict:
    """Pair each tile of `tiles_dir` with its feature table (same stem); write the manifest."""
    by_stem = {Path(p).stem: str(p) for p in feature_paths}
    pairs = []
    for tile in tile_paths(tiles_dir):
        if tile.stem not in by_stem:
            raise CloudFormatError(tile, "no feature table for this tile")
        pairs.append({"tile": str(tile), "features": by_stem[tile.stem]})
    manifest = {"tiles": pairs}
    write_json(out, manifest, indent=1)
    return manifest


def read_feature_manifest(path: str | Path) -> tuple[list[str], list[str]]:
    """(feature table paths, tile paths), row-aligned pairs in tile order."""
    try:
        pairs = json.loads(Path(path).read_text())["tiles"]
        return [p["features"] for p in pairs], [p["tile"] for p in pairs]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CloudFormatError(path, f"not a readable feature manifest ({exc})") from exc
