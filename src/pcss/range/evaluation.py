"""Chapter 3's scoring: a trained range network on a split's frames, its labels back on points.

``evaluate_network``: the model and a test split's frames -> predictions per pixel, back to every
point (hidden ones included) with and without the KNN post-processing -> one point confusion
matrix over the split (unlabelled points ignored) -> the metrics document; and the first frames'
images and points for the figures.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import torch

from pcss.io.atomic import atomic_path
from pcss.range.bands import BandStats
from pcss.range.data import RangeImages
from pcss.range.frames import load_frame
from pcss.range.images import frame_paths, read_images
from pcss.range.postprocess import knn_refine
from pcss.range.training import SIDECAR_KIND, build_from_architecture
from pcss.results.metrics import confusion_matrix, metrics_json, scores
from pcss.results.run import run_keys
from pcss.train import pick_device, predict_logits
from pcss.train.publish import load_model
from pcss.train.sidecars import agree, check_neighbourhood

SIDECAR_SCHEMA = "range_model"
MAX_PIXELS = 2**21        # an image's height x width (the thesis's largest: 64 x 2048 = 2**17)


def load_range_model(path: str | Path, device="cpu"):
    """A trained network and its sidecar; loading executes nothing (safetensors + JSON), and
    allocates nothing before the sidecar is checked (``range_model`` schema,
    ``check_range_sidecar``) and the weights' shapes fit its architecture."""
    return load_model(path, SIDECAR_KIND, build_from_architecture, device, schema=SIDECAR_SCHEMA,
                      check=check_range_sidecar)


def check_range_sidecar(sidecar: Mapping[str, Any]) -> None:
    """ValueError naming the keys where a schema-valid sidecar disagrees with itself."""
    arch, bands, n_classes = sidecar["architecture"], sidecar["bands"], len(sidecar["class_names"])
    agree("architecture/in_channels", arch["in_channels"], "the bands and the mask", len(bands) + 1)
    agree("architecture/n_classes", arch["n_classes"], "the number of class_names", n_classes)
    if sidecar["label_codes"] is not None:
        agree("label_codes (one per class)", len(sidecar["label_codes"]), "the number of class_names", n_classes)
    for key in ("weights", "pixel_counts"):   # the loss's weights, one per class
        agree(f"class_weights/{key} (one per class)", len(sidecar["class_weights"][key]),
              "the number of class_names", n_classes)
    _check_stats(sidecar["normalisation"], bands)
    _check_projection(sidecar["projection"], sidecar["sensor_grid"])
    check_neighbourhood(sidecar["feature_spec"], "feature_spec")


def _check_stats(normalisation: Mapping[str, Any], bands: Sequence[str]) -> None:
    stats = normalisation["stats"]
    if (stats is None) != (normalisation["mode"] == "per_frame"):
        raise ValueError(f"normalisation/stats: mode {normalisation['mode']!r} has "
                         f"{'no' if stats is None else 'stored'} band statistics")
    if stats is None:
        return
    for key in ("count", "mean", "std", "m2"):
        agree(f"normalisation/stats/{key} (its length)", len(stats[key]), "its names", len(stats["names"]))
    missing = [b for b in bands if b not in stats["names"]]
    if missing:
        raise ValueError(f"normalisation/stats/names {stats['names']} has no statistics for band(s) {missing}")
    if not any(stats["count"]):   # statistics of no pixel: every band's mean and spread undefined
        raise ValueError(f"normalisation/stats/count {stats['count']}: the statistics are of no training pixel")


def _check_projection(projection: Mapping[str, Any], sensor_grid: Mapping[str, Any] | None) -> None:
    pixels = projection["height"] * projection["width"]
    if pixels > MAX_PIXELS:
        raise ValueError(f"projection/height x width is {pixels:,} pixels, more than the {MAX_PIXELS:,} an image may have")
    if projection["kind"] == "sensor":   # a raw scan's rings and columns are read with the sensor grid
        agree("projection/rings", projection["rings"], "projection/height", projection["height"])
        grid = {k: (sensor_grid or {}).get(k) for k in ("rings", "columns")}
        agree("sensor_grid", grid, "projection's rings and columns",
              {k: projection[k] for k in ("rings", "columns")})
    elif not projection["fov_down"] < projection["fov_up"]:
        raise ValueError(f"projection/fov_down {projection['fov_down']} is not below projection/fov_up "
                         f"{projection['fov_up']}")


def model_inputs(sidecar: Mapping[str, Any]):
    """The band names and the statistics (None: per frame) a model's inputs are made with."""
    norm = sidecar["normalisation"]
    stats = BandStats.from_dict(norm["stats"]) if norm.get("stats") else None
    return list(sidecar["bands"]), stats


def predict_frames(model, sidecar, paths: Sequence[Path], *, batch_size: int = 1, device="auto"):
    """(frame, predicted label image) per saved frame, in order."""
    bands, stats = model_inputs(sidecar)
    data = RangeImages(paths, bands, stats)
    for path, logits in zip(paths, _unbatched(predict_logits(model, data, batch_size=batch_size, device=device))):
        yield load_frame(path), logits.argmax(0).numpy()


class LoadedFrames(RangeImages):
    """Frames already in memory (raw scans being labelled)."""

    def __init__(self, frames, bands, stats):
        super().__init__([], bands, stats)
        self.frames = list(frames)

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, index: int):
        return self.item(self.frames[index], index)


def predict_loaded(model, sidecar, frames, device):
    bands, stats = model_inputs(sidecar)
    for logits in _unbatched(predict_logits(model, LoadedFrames(frames, bands, stats), batch_size=1, device=device)):
        yield logits.argmax(0).numpy()


def _unbatched(batches):
    for batch in batches:
        yield from batch


def point_predictions(frame, label_image: np.ndarray, n_classes: int, knn: Mapping[str, Any] | None):
    """Every point's class: its pixel's, then (knn given) RangeNet++'s KNN vote."""
    plain = frame.pixel_map.back_project(label_image, fill=-1)
    if not knn:
        return plain, plain
    refined = knn_refine(frame.range_image, label_image, frame.pixel_map, frame.point_range, n_classes,
                         k=knn["k"], window=knn["window"], sigma=knn["sigma"], cutoff=knn["cutoff"])
    return plain, refined


def evaluate_network(model_path: str | Path, images_manifest: str | Path, metrics_path: str | Path,
                     frames_path: str | Path, settings: Mapping[str, Any], *, split: str, dataset: str,
                     threads: int | None = None, progress: bool = True) -> dict[str, Any]:
    """Point metrics of one model on one split; the first ``figure_frames`` frames kept for figures."""
    from tqdm import tqdm

    if threads:
        torch.set_num_threads(threads)
    device = pick_device("auto")
    model, sidecar = load_range_model(model_path, device="cpu")
    model.to(device)
    doc = read_images(images_manifest)
    names, n = sidecar["class_names"], len(sidecar["class_names"])
    post = dict(settings["postprocess"])
    use_knn = post.get("use") == "knn"
    cms = {"plain": np.zeros((n, n), np.int64), "knn": np.zeros((n, n), np.int64)}
    dropped = {"labelled points without a pixel (zero range)": 0}
    keep, figure = int(settings.get("figure_frames", 1)), {}
    start = time.perf_counter()
    paths = frame_paths(doc)
    for i, (frame, image) in enumerate(tqdm(predict_frames(model, sidecar, paths, device=device), total=len(paths),
                                            desc="evaluate", unit="frame", disable=not progress)):
        plain, refined = point_predictions(frame, image, n, post if use_knn else None)
        truth = frame.point_class.astype(np.int64)
        labelled = truth >= 0
        dropped["labelled points without a pixel (zero range)"] += int(np.count_nonzero(labelled & (plain < 0)))
        ok = labelled & (plain >= 0)
        cms["plain"] += confusion_matrix(truth[ok], plain[ok], n)
        cms["knn"] += confusion_matrix(truth[ok], refined[ok], n)
        if i < keep:
            figure[f"frame{i}"] = _figure_arrays(frame, image, refined)
    seconds = time.perf_counter() - start
    chosen = cms["knn"] if use_knn else cms["plain"]
    entry = sidecar.get("entry", sidecar["architecture"]["network"])   # a variant's name (squeezesegv2_crf)
    run = run_keys("range", entry, sidecar["setting"], dataset, split,
                   method_label=settings["network_label"], variant_label=sidecar["setting_label"],
                   width=sidecar["projection"].get("width"), bands=sidecar["bands"],
                   feature_spec=sidecar["feature_spec"], postprocess=post.get("use"))
    extra = {"without_postprocess": _summary(scores(cms["plain"])),
             "postprocess": post, "frames": len(paths), "parameters": sidecar["parameters"],
             "best_epoch": sidecar["best_epoch"], "device": str(device)}
    if not use_knn:
        extra["without_postprocess"]["note"] = "post-processing off: the same matrix"
    result = metrics_json(metrics_path, chosen, names, train_seconds=sidecar["train_seconds"],
                          test_seconds=seconds, dropped=dropped, run=run,
                          config={"sidecar": {k: sidecar[k] for k in ("architecture", "bands", "projection",
                                                                       "feature_spec", "training")}},
                          extra=extra)
    _save_figure_frames(frames_path, figure, names)
    return result


def _summary(s: Mapping[str, Any]) -> dict[str, Any]:
    return {"mean_iou": _float(s["mean_iou"]), "overall_accuracy": _float(s["overall_accuracy"]),
            "iou": [_float(v) for v in s["iou"]]}


def _float(v) -> float | None:
    v = float(v)
    return None if np.isnan(v) else v


def _figure_arrays(frame, label_image, point_pred) -> dict[str, np.ndarray]:
    return {"truth_image": frame.labels.astype(np.int16), "pred_image": label_image.astype(np.int16),
            "range_image": frame.range_image.astype(np.float32),
            "xyz": frame.xyz.astype(np.float32), "truth": frame.point_class.astype(np.int16),
            "pred": point_pred.astype(np.int16)}


def _save_figure_frames(path: str | Path, figure: Mapping[str, Mapping[str, np.ndarray]], names) -> None:
    arrays = {f"{key}/{name}": value for key, arrays in figure.items() for name, value in arrays.items()}
    arrays["class_names"] = np.array(list(names))
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
