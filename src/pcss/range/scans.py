"""Labelling raw scans with a trained range network (``pcss label-frames``): a ``.bin`` scan as
the model's range frame, its predicted classes written as a ``.label`` file."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from pcss.io.atomic import atomic_path
from pcss.range.evaluation import point_predictions, predict_loaded
from pcss.range.frames import make_frame


def scan_frame(path: str | Path, sidecar: Mapping[str, Any], *, threads: int | None = None):
    """A raw ``.bin`` scan as the model's range frame: its projection, feature spec and bands."""
    from pcss.features.columns import split_column
    from pcss.features.registry import resolve
    from pcss.features.tiles import tile_feature_table
    from pcss.range.bands import feature_columns, needs_features

    grid = sidecar.get("sensor_grid") if sidecar["projection"].get("kind") == "sensor" else None
    table = read_scan(path, grid)
    bands = list(sidecar["bands"])
    features = None
    if needs_features(bands):
        wanted = [split_column(c)[0] for c in feature_columns(bands, sidecar["feature_spec"]).values()]
        features = tile_feature_table(table, sidecar["feature_spec"], resolve(wanted),
                                      threads=threads, tile_file=str(path))
    return make_frame(table, features, sidecar["projection"], sidecar["feature_spec"], bands)


def read_scan(path: str | Path, grid: Mapping[str, Any] | None = None):
    """A raw scan's points (with ring and column ids on a sensor grid) as a frame tile, its labels
    left unread: labelling needs none, and a missing or damaged ``.label`` beside a good scan
    must not stop it."""
    from pcss.io.canonical import update_metadata
    from pcss.io.kitti import read_kitti

    table = read_kitti(path, grid=grid, read_labels=False)
    return update_metadata(table, tile={"id": Path(path).stem, "mode": "frames"})


def label_scan(model, sidecar: Mapping[str, Any], path: str | Path, target: str | Path, *, codes: str = "index",
               knn: bool = True, device="cpu", threads: int | None = None) -> tuple[int, int]:
    """Write ``target`` (.label, uint32) for one raw scan; returns (points, points in the image)."""
    frame = scan_frame(path, sidecar, threads=threads)
    image = next(iter(predict_loaded(model, sidecar, [frame], device)))
    n_classes = len(sidecar["class_names"])
    post = {"k": 5, "window": 5, "sigma": 1.0, "cutoff": 1.0, **(sidecar.get("postprocess") or {})}
    _, labels = point_predictions(frame, image, n_classes, post if knn else None)
    values = np.where(labels >= 0, labels, 0).astype(np.int64)
    if codes == "raw":
        lut = np.asarray(sidecar["label_codes"], np.int64)
        values = np.where(labels >= 0, lut[np.clip(labels, 0, None)], 0)
    with atomic_path(target) as tmp:
        values.astype(np.uint32).tofile(tmp)
    return int(labels.size), int(np.count_nonzero(frame.rows >= 0))
