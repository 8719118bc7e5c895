"""A saved Chapter 2 model on any cloud: compute the features it needs, predict every point.

    from pcss.classic.apply import predict_cloud
    result = predict_cloud(load_model("rf.pcssmodel"), io.read("in.laz"), to_metres=0.3048)
    result.codes       # LAS classification per point (or class index), uint8 / int16
    result.predicted   # True where the model classified the point itself

The features are exactly the model's: its stored neighbourhood spec(s) and feature list
(``SavedModel.neighbourhoods`` / ``.features`` / ``.feature_columns``), computed on the whole
cloud with coordinates scaled to metres (``to_metres``; the radii are metres). ``height`` is
z in metres, as in training (z of the cloud times ``to_metres``, its offset added back).

A model trained with a per-cloud normalisation (``pcss.classic.normalise``) scales the
features with the statistics of ``cloud`` itself, as the workflow scaled each split's: the labels
then depend on the cloud they are computed in (a cut-out of a file may be labelled
differently from the whole file).

Points whose features are undefined at the model's support (fewer neighbours than a covariance
needs) cannot be classified by it. ``fill="nearest"`` (default) gives them the class of the
nearest classified point (3-D), so that every point has a class; ``fill="none"`` writes
``undefined_code`` there. Either way ``predicted`` says which points the model classified.

Output codes: ``codes="las"`` maps class index -> the LAS code stored with the model
(``las_codes`` in its metadata: the dataset's own LAS codes, or the ASPRS codes of the class
names; see ``pcss.classic.codes.las_codes``); ``"index"`` writes the class index; ``"auto"``
is ``las`` when the model has codes, else ``index``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa

from pcss.errors import ConfigError

log = logging.getLogger(__name__)

UNCLASSIFIED = 1          # ASPRS "never classified / unclassified"
INDEX_UNDEFINED = -1


@dataclass
class CloudPrediction:
    """Per-point output of ``predict_cloud`` (row-aligned with the input cloud)."""

    codes: np.ndarray            # int32: what goes into the classification column
    class_index: np.ndarray      # int16 class id, -1 where not classified (fill="none")
    predicted: np.ndarray        # bool: classified by the model (not filled)
    code_kind: str               # "las" or "index"
    class_names: list[str]
    counts: dict[str, Any] = field(default_factory=dict)


def model_features(saved, xyz_m: np.ndarray, threads: int | None = None) -> np.ndarray:
    """The model's feature matrix (float32, n x d, NaN where undefined) for points in metres
    (original coordinates). ``height_above_ground`` takes a ground model fitted to this cloud
    with the settings the model was trained with."""
    from pcss.features.compute import compute_features, point_features
    from pcss.features.ground import GroundSettings, fit_ground

    ground = None
    if "height_above_ground" in saved.features:
        ground = fit_ground(xyz_m, GroundSettings(**saved.metadata.get("ground", {})))
    columns: dict[str, np.ndarray] = {}
    for spec in list(saved.neighbourhoods) or [None]:
        if spec is None:   # a model of point features only (height): no neighbourhood at all
            columns.update(point_features(xyz_m, saved.features, ground=ground))
            continue
        columns.update(compute_features(xyz_m, spec, saved.features, threads=threads, ground=ground))
    missing = [c for c in saved.feature_columns if c not in columns]
    if missing:
        raise ValueError(f"the model needs column(s) {missing} that its neighbourhoods "
                         f"{saved.neighbourhoods} do not give")
    return np.column_stack([np.asarray(columns[c], np.float32) for c in saved.feature_columns])


def predict_cloud(saved, cloud: pa.Table, *, to_metres: float = 1.0, threads: int | None = None,
                  fill: str = "nearest", codes: str = "auto",
                  undefined_code: int | None = None) -> CloudPrediction:
    """Classify every point of ``cloud`` (a canonical table) with ``saved`` (see module doc)."""
    from pcss.classic.classifiers import predict
    from pcss.classic.jobs import model_normalisation, set_threads
    from pcss.classic.normalise import CloudStats, normalise
    from pcss.io import canonical

    if fill not in ("nearest", "none"):
        raise ConfigError(f"fill must be 'nearest' or 'none', got {fill!r}")
    if codes not in ("auto", "las", "index"):
        raise ConfigError(f"codes must be 'auto', 'las' or 'index', got {codes!r}")
    las = saved.metadata.get("las_codes")
    if codes == "las" and not las:
        raise ConfigError("the model stores no LAS codes for its classes: use codes 'index'")
    kind = "las" if (codes == "las" or (codes == "auto" and las)) else "index"
    n = cloud.num_rows
    if n == 0:
        raise ValueError("the cloud has no points")
    offset = canonical.metadata(cloud).get("offset") or [0.0, 0.0, 0.0]
    with np.errstate(over="ignore"):   # refused below
        xyz = np.column_stack([cloud.column(a).to_numpy().astype(np.float64) + float(o)
                               for a, o in zip("xyz", offset)]) * float(to_metres)
    overflowed = int(np.count_nonzero(~np.isfinite(xyz).all(axis=1)))
    if overflowed:   # the cloud's own coordinates are finite (pcss.io checks them on reading)
        raise ConfigError(f"to_metres={to_metres} (--to-metres): {overflowed} point(s) get coordinates in "
                          "metres that are not finite")
    X = model_features(saved, xyz, threads)
    # a per-cloud mode scales with this cloud's own statistics, as the workflow does a split's
    X = normalise(X, model_normalisation(saved), CloudStats.of(X))
    defined = np.isfinite(X).all(axis=1)
    index = np.full(n, INDEX_UNDEFINED, dtype=np.int16)
    set_threads(saved.pipeline, threads)
    if defined.any():
        pred, seconds = predict(saved.pipeline, X[defined], threads=threads)
        index[defined] = pred
    else:
        seconds = 0.0
        log.warning("no point has defined features at the model's support %s",
                    saved.neighbourhoods)
    filled = 0
    if fill == "nearest" and defined.any() and not defined.all():
        from scipy.spatial import cKDTree

        tree = cKDTree(xyz[defined])
        _, nearest = tree.query(xyz[~defined], k=1, workers=threads or 1)
        index[~defined] = index[defined][nearest]
        filled = int((~defined).sum())
    # int32: the canonical dtype of a class column (pcss.io.canonical)
    if kind == "las":
        lut = np.asarray(las, dtype=np.int64)
        undefined = UNCLASSIFIED if undefined_code is None else int(undefined_code)
        out = np.where(index >= 0, lut[np.clip(index, 0, len(lut) - 1)], undefined).astype(np.int32)
    else:
        undefined = INDEX_UNDEFINED if undefined_code is None else int(undefined_code)
        out = np.where(index >= 0, index, undefined).astype(np.int32)
    counts = {"points": n, "predicted": int(defined.sum()), "filled_nearest": filled,
              "unclassified": int((index < 0).sum()), "predict_seconds": seconds}
    return CloudPrediction(out, index, defined, kind, list(saved.class_names), counts)


def with_prediction(cloud: pa.Table, result: CloudPrediction, column: str = "class",
                    las: bool = False) -> pa.Table:
    """The cloud with the prediction column (and ``predicted``: 1 = by the model, 0 = filled).

    For LAS output (``las=True``) an existing column of that name is replaced and class
    indices that do not fit a LAS classification (negative) are refused.
    """
    from pcss.io import canonical

    values = result.codes
    if las and values.size and (values.min() < 0 or values.max() > 255):
        raise ConfigError("codes outside 0..255 cannot be a LAS classification (unclassified "
                         "points with class indices): pass undefined_code in 0..255")
    meta = canonical.metadata(cloud)
    names = [c for c in cloud.column_names if c not in (column, "predicted")]
    table = cloud.select(names)
    table = table.append_column(column, pa.array(values))
    table = table.append_column("predicted", pa.array(result.predicted.astype(np.uint8)))
    meta = {**meta, "class_names": result.class_names, "prediction": {
        "column": column, "codes": result.code_kind, **result.counts}}
    return canonical.with_metadata(table, meta)
