"""The Chapter 2 workflow steps as library calls: train one cell, evaluate it, importance.

The workflow's scripts (workflow/scripts/*_classic.py) only read their inputs' paths and call
these; everything is testable without Snakemake.

- ``train_cell``: the seeded training sample of one support, a fitted pipeline saved with its
  feature columns, class names, neighbourhood and metadata (train seconds, what was dropped and
  why, LAS codes for ``pcss predict``), plus a small JSON of the same facts;
- ``evaluate_cell``: a saved model on every labelled core point of a test split that has
  defined features at its support; the metrics document (``pcss.results.metrics``) with train
  and test seconds and the counts dropped (test and train), and the per-point predictions of
  the split's core points (-1 where a point was not evaluated) for the top-down figures;
- ``train_and_evaluate``: the workflow's one job per (experiment, classifier): ``train_cell``
  at each support, then ``evaluate_cell`` of that model on every test split, in one process
  (one interpreter, one import of scikit-learn, the manifests read once);
- ``importance_cell``: impurity importance of a forest and permutation importance on the pooled
  test splits, as an importance document (``pcss.results.importance``).

Every document's ``run`` has the neutral keys of ``pcss.results.run``: stage ``classic``,
method = the classifier (``rf``, label ``RF``), variant = the support (``r1.5``, label
``R1.5``), dataset, split = the test split; and ``train_split`` beside them.

Points with undefined features at a support are dropped from that support's train and test
sets, as the thesis does (section 2.5); ``dropped`` in the train info and the metrics says how
many, by reason (``undefined_features``, ``ignored``, ``non_core``, ``not_sampled``).
"""

from __future__ import annotations

import logging
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from pcss.classic.classifiers import CLASSIFIERS, build_classifier, canonical_name, fit_model, predict
from pcss.classic.data import point_set, scale_name, training_set
from pcss.classic.importance import forest_importance
from pcss.classic.model_io import load_model, save_model
from pcss.classic.normalise import DEFAULT as DEFAULT_NORMALISATION
from pcss.classic.normalise import check_mode, normalise, record
from pcss.features.columns import split_column
from pcss.io.atomic import write_json
from pcss.results.importance import importance_document
from pcss.results.metrics import confusion_matrix, metrics_dict, metrics_json
from pcss.results.predictions import write_predictions
from pcss.results.run import run_keys

log = logging.getLogger(__name__)

STAGE = "classic"


def classic_run(classifier: str, scale: str, dataset: str | None, split: str | None = None,
                **extra: Any) -> dict[str, Any]:
    """The run keys of a Chapter 2 document (see module docstring)."""
    method = canonical_name(classifier)
    scale = scale_name(scale)
    return run_keys(STAGE, method, scale, dataset, split, method_label=CLASSIFIERS[method].label,
                    variant_label=scale[0].upper() + scale[1:], **extra)


def _setting(meta: Mapping[str, Any]) -> dict[str, Any]:
    """The comparison setting a model was trained in (none for an experiment's default)."""
    return {k: meta[k] for k in ("setting", "setting_label") if meta.get(k) is not None}


def model_normalisation(saved) -> str:
    """The normalisation mode a model was trained with (``train`` for models without one)."""
    return check_mode((saved.metadata.get("normalisation") or {}).get("mode", DEFAULT_NORMALISATION))


def set_threads(model, threads: int | None) -> None:
    """Set ``n_jobs`` of a fitted pipeline's estimator (when it has one) to ``threads``."""
    est = model[-1] if hasattr(model, "steps") else model
    if threads and "n_jobs" in est.get_params():
        est.set_params(n_jobs=int(threads))


def _class_counts(y: np.ndarray, class_names: Sequence[str]) -> dict[str, int]:
    counts = np.bincount(np.asarray(y, np.int64), minlength=len(class_names))
    return {str(n): int(c) for n, c in zip(class_names, counts)}


def train_cell(features: Sequence, tiles: Sequence, scale: str, classifier: str,
               params: Mapping[str, Any] | None, class_names: Sequence[str], *, model_path,
               info_path=None, sample: int | None, seed: int, threads: int = 1,
               feature_names: Sequence[str] | None = None, neighbourhood: str | None = None,
               las_codes: Sequence[int] | None = None, ignore: int = -1,
               normalisation: str = DEFAULT_NORMALISATION, ground=None,
               ground_settings: Mapping[str, Any] | None = None,
               run: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Fit ``classifier`` on the training sample of one support; save model (+ info JSON).

    ``normalisation``: ``pcss.classic.normalise`` mode (per-cloud modes scale the sample with
    the statistics of the whole training split). ``ground``: the training split's ground
    model (or its file) for ``height_above_ground``, fitted with ``ground_settings`` (stored,
    so that ``pcss predict`` fits a new cloud's ground alike). ``run``: the dataset and what
    else identifies the cell (``dataset``, ``train_split``, ``setting``, ...).
    Returns the info dict. ValueError when no training point has defined features.
    """
    scale = scale_name(scale)
    check_mode(normalisation)
    run = dict(run or {})
    train = training_set(features, tiles, scale, size=sample, seed=seed,
                         feature_names=feature_names, ignore=ignore, ground=ground)
    where = f"{run.get('dataset', 'dataset')}/{run.get('train_split', 'train')} at {scale}"
    if len(train) == 0:
        raise ValueError(f"{where}: no labelled core point has defined features (dropped: "
                         f"{train.dropped}); leave this support out of the experiment's supports")
    counts = _class_counts(train.y, class_names)
    absent = [n for n, c in counts.items() if c == 0]
    if absent:
        log.warning("%s: class(es) %s have no training point; the model cannot predict them",
                    where, absent)
    if train.dropped.get("undefined_features"):
        log.info("%s: %d labelled core points dropped for undefined features",
                 where, train.dropped["undefined_features"])
    model = build_classifier(classifier, params, threads=threads, seed=seed)
    seconds = fit_model(model, normalise(train.X, normalisation, train.stats), train.y, threads=threads)
    info = {
        **run, "classifier": canonical_name(classifier), "scale": scale,
        "params": dict(params or {}), "seed": seed, "sample": sample, "threads": threads,
        "train_seconds": seconds, "train_points": len(train), "class_counts": counts,
        "classes_without_training_points": absent, "dropped": train.dropped,
        "feature_columns": train.columns, "class_names": list(class_names), "ignore": ignore,
        "las_codes": None if las_codes is None else [int(c) for c in las_codes],
        "normalisation": record(normalisation, train.stats if normalisation != "train" else None,
                                train.columns),
        "estimator": repr(model[-1]),
    }
    if "height_above_ground" in (feature_names or ()):
        info["ground"] = dict(ground_settings or {})
    # radius columns say their own neighbourhood (r1.5); a kNN / min-count scale needs its spec
    save_model(model_path, model, train.columns, class_names, metadata=info,
               neighbourhoods=None if scale.startswith("r") else neighbourhood)
    if info_path is not None:
        write_json(info_path, info)
    return info


def evaluate_cell(model_path, features: Sequence, tiles: Sequence, *, split: str,
                  metrics_path=None, predictions_path=None, threads: int = 1,
                  ground=None) -> dict[str, Any]:
    """Score a saved model on one test ``split``; write the metrics JSON and the core-point
    predictions. ``ground``: the test split's own ground model (``height_above_ground``).
    Returns the metrics document."""
    saved = load_model(model_path)
    meta = saved.metadata
    scale = meta.get("scale") or next((s for _, s in map(split_column, saved.feature_columns) if s), None)
    test = point_set(features, tiles, scale, saved.features, ignore=meta.get("ignore", -1),
                     ground=ground)
    if test.columns != saved.feature_columns:
        raise ValueError(f"{model_path}: trained on {saved.feature_columns}, the test tables give "
                         f"{test.columns}")
    set_threads(saved.pipeline, threads)
    mode = model_normalisation(saved)
    pred, test_seconds = predict(saved.pipeline, normalise(test.X, mode, test.stats), threads=threads)
    names = saved.class_names
    cm = confusion_matrix(test.y, pred, len(names))
    run = classic_run(meta["classifier"], scale, meta.get("dataset"), split,
                      train_split=meta.get("train_split"), **_setting(meta))
    dropped = {**test.dropped, **{f"train_{k}": v for k, v in (meta.get("dropped") or {}).items()}}
    labelled = len(test) + test.dropped.get("undefined_features", 0)
    extra = {"train_points": meta.get("train_points"),
             "defined_fraction": (len(test) / labelled) if labelled else None,
             "model": str(model_path)}
    config = {"classifier": meta.get("classifier"), "params": meta.get("params", {}),
              "seed": meta.get("seed"), "sample": meta.get("sample"),
              "neighbourhood": meta.get("neighbourhood"), "threads": threads,
              "feature_columns": saved.feature_columns, "normalisation": mode}
    kwargs = dict(train_seconds=meta.get("train_seconds"), test_seconds=test_seconds,
                  dropped=dropped, config=config, run=run, extra=extra)
    doc = (metrics_json(metrics_path, cm, names, **kwargs) if metrics_path is not None
           else metrics_dict(cm, names, **kwargs))
    if predictions_path is not None:
        full = np.full(test.core_points or 0, -1, dtype=np.int16)
        full[test.index] = pred
        write_predictions(predictions_path, full, {**run, "class_names": list(names)})
    if test.dropped.get("undefined_features"):
        log.info("%s: %d of %d labelled test points dropped for undefined features",
                 scale, test.dropped["undefined_features"], labelled)
    return doc


def train_and_evaluate(cells: Sequence[Mapping[str, Any]], train: tuple[Sequence, Sequence],
                       tests: Mapping[str, tuple[Sequence, Sequence]], classifier: str,
                       params: Mapping[str, Any] | None, class_names: Sequence[str], *,
                       threads: int = 1, train_ground=None,
                       test_grounds: Mapping[str, Any] | None = None,
                       **train_options: Any) -> list[dict[str, Any]]:
    """Train ``classifier`` at each cell's support and score the model on each cell's tests.

    ``cells``: ``{"scale", "model", "info", "tests": [{"split", "metrics", "predictions"}]}``
    (the files each writes); ``train`` and ``tests``: (features, tiles) of the training split and
    of each test split by name; ``train_ground`` / ``test_grounds``: their ground models
    (``height_above_ground``); ``train_options``: the rest of ``train_cell``'s keywords. Each
    model is evaluated from its saved file, as ``pcss predict`` would read it. Returns the
    metrics documents in order.
    """
    test_grounds = dict(test_grounds or {})
    docs = []
    for n, cell in enumerate(cells, 1):
        info = train_cell(*train, cell["scale"], classifier, params, class_names, model_path=cell["model"],
                          info_path=cell["info"], threads=threads, ground=train_ground, **train_options)
        log.info("%s %s (%d of %d): %d training points (%s), %.2f s; dropped %s", classifier, info["scale"], n,
                 len(cells), info["train_points"], info["class_counts"], info["train_seconds"], info["dropped"])
        for test in cell["tests"]:
            doc = evaluate_cell(cell["model"], *tests[test["split"]], split=test["split"],
                                metrics_path=test["metrics"], predictions_path=test["predictions"],
                                threads=threads, ground=test_grounds.get(test["split"]))
            oa = doc["overall_accuracy"]
            log.info("%s %s on %s: OA %s on %d points, test %.2f s; dropped %s", classifier, info["scale"],
                     test["split"], "n/a" if oa is None else f"{100 * oa:.2f}%", doc["points"],
                     doc["test_seconds"], doc["dropped"])
            docs.append(doc)
    return docs


def importance_cell(model_path, test_sets: Iterable[tuple[Sequence, Sequence]], *,
                    splits: Sequence[str] = (), permutation: bool = True, n_repeats: int = 5,
                    sample_size: int | None = 20_000, seed: int = 0,
                    threads: int = 1, grounds: Sequence | None = None) -> dict[str, Any]:
    """Impurity importance of a saved forest, and permutation importance on the test points of
    every (features, tiles) test split pooled (``splits`` names them; ``grounds``: their
    ground models, for ``height_above_ground``)."""
    saved = load_model(model_path)
    meta = saved.metadata
    scale = meta.get("scale")
    X = y = None
    points = 0
    if permutation:
        test_sets = list(test_sets)
        grounds = list(grounds) if grounds is not None else [None] * len(test_sets)
        sets = [point_set(f, t, scale, saved.features, ignore=meta.get("ignore", -1), ground=g)
                for (f, t), g in zip(test_sets, grounds)]
        mode = model_normalisation(saved)
        X = np.concatenate([normalise(s.X, mode, s.stats) for s in sets])
        y = np.concatenate([s.y for s in sets])
        points = int(len(y))
    set_threads(saved.pipeline, threads)
    body = forest_importance(saved.pipeline, saved.feature_columns, X if points else None,
                             y if points else None, n_repeats=n_repeats, sample_size=sample_size,
                             seed=seed, threads=threads)
    run = classic_run(meta["classifier"], scale, meta.get("dataset"),
                      train_split=meta.get("train_split"), test_splits=list(splits),
                      **_setting(meta))
    features = [split_column(c)[0] for c in saved.feature_columns]
    return importance_document(run, {**body, "features": features, "test_points": points})
