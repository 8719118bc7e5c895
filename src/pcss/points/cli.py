"""``pcss predict MODEL IN OUT`` with a RandLA-Net or a Superpoint Graph model (Chapter 4).

    pcss predict results/points/models/toronto3d/T8/randlanet.safetensors my_street.laz labelled.laz

MODEL is the ``.safetensors`` weights of ``pcss.points.jobs.train_randlanet`` with their JSON
sidecar beside them (``MODEL`` minus ``.safetensors`` plus ``.json``, ``"kind": "point network"``);
loading reads the sidecar as JSON and the weights through safetensors: it executes nothing (a
pickle renamed ``.safetensors`` is refused from its first bytes, unopened).

The network's inputs are its subset's columns (the sidecar's ``columns``, in that order):

- cloud columns, taken from IN as stored: ``red``/``green``/``blue`` (also written ``r``/``g``/``b``),
  ``intensity``...; a column IN lacks (RGB in a LAS without colour) is an error naming it.
  Colours: the training tables hold 0-255 (the thesis's datasets store 8-bit colours); with
  ``--colours auto`` a cloud whose colours exceed 255 (16-bit LAS colours) is divided by 257 to
  0-255, ``--colours 16-bit`` always does, ``--colours as-stored`` never (a model trained on
  16-bit colours);
- geometric features (``verticality_k100``...), computed on IN with the model's neighbourhood
  (the sidecar's ``neighbourhood``, e.g. ``k100-d0.5``) by ``pcss.features``, in metres; an
  undefined feature (too few neighbours) is 0, as in training; then standardised with the
  training split's statistics stored in the model.

Coordinates: metres (``--unit`` / ``--to-metres`` as for a classic model), in the training's
frame: the original coordinates minus the model's offset (the training tiles' offset, in its
sidecar); each patch is then centred on its own mean in x, y and z and scaled to its bounding
box, as in training, so the network sees shapes, never where they lie. Where that leaves the cloud more than 10 km from the model's origin in x or y (a
file far from the training area), x and y are taken relative to the cloud's own minimum (whole
metres) instead, to keep float32 precision (the network sees x, y only relative to its patch).

A model ``pcss import-model open3d-ml`` wrote from an Open3D-ML checkpoint is labelled the same
way: its offset is the frame its dataset class put points in (Toronto-3D's UTM offset), its
columns and their scaling what that class fed (RGB 0-255, or none), its classes that dataset's.

A Superpoint Graph model (``"kind": "superpoint graph"``, ``pcss.points.spg_jobs``) partitions
IN whole with the partition settings of its training (its sidecar's ``partition``), links the
superpoints as its training graphs were (``adjacency``), and gives each point its superpoint's
class (the logits averaged over the sidecar's ``test_samples`` draws, as the evaluation does).

The inputs are made by ``pcss.points.apply.model_cloud``. RandLA-Net's test pass is the evaluation's
(``pcss.points.data.predict_split``): grid sub-sampling,
the spatially regular sampler, probabilities voted over passes until every point has been seen,
then every original point labelled from its nearest sub-sampled point. OUT:

- LAS/LAZ: the input's points and fields, the LAS classification set to the predicted class
  index (0, 1, ... into the model's classes, listed in the printed line and stored in the file's
  pcss metadata) and the input's own classification kept as the extra-bytes field ``label``;
- Parquet / PLY: the same columns, the class index under ``--column`` (default ``class``).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from typing import Any, Mapping, Sequence

from pcss.errors import CloudFormatError, ConfigError

log = logging.getLogger(__name__)

# The options only a point-network model uses (argparse dests); their default is None ("not
# given"), which run_predict_points reads as the value in POINT_DEFAULTS.
POINT_OPTIONS = ("device", "colours")
POINT_DEFAULTS = {"device": "auto", "colours": "auto"}
# pcss.points.apply.COLOUR_MODES, written here too: building the parser imports no numpy or torch
COLOUR_MODES = ("auto", "as-stored", "16-bit")


def add_point_arguments(p: argparse.ArgumentParser, only: str = "") -> argparse.ArgumentParser:
    """The options of a point-network ``predict`` (``POINT_OPTIONS``); ``only`` ends their help."""
    p.add_argument("--device", metavar="DEVICE",
                   help="auto (CUDA when there is a GPU, the default), cpu, cuda or cuda:N" + only)
    p.add_argument("--colours", choices=COLOUR_MODES,
                   help="colour depth of IN: auto (default: 16-bit when a colour exceeds 255, divided "
                        "by 257 to the training's 0-255), as-stored or 16-bit" + only)
    return p


def run_predict_points(args: argparse.Namespace) -> None:
    """``pcss predict`` with a point-network model (see the module docstring)."""
    from pathlib import Path

    import numpy as np
    import torch

    from pcss import io
    from pcss.io.atomic import refuse_overwriting_inputs
    from pcss.io.units import unit_factor, unstated_unit_note
    from pcss.points.apply import model_cloud, with_labels
    from pcss.points.data import PassProgress, predict_split
    from pcss.points.jobs import load_point_model
    from pcss.points.spg_jobs import SIDECAR_KIND as SPG_KIND
    from pcss.points.spg_jobs import label_cloud, load_spg_model
    from pcss.train import pick_device
    from pcss.train.model_files import ModelFileError, read_sidecar

    logging.basicConfig(level=logging.WARNING)
    sidecar_file = Path(args.model).with_suffix(".json")
    refuse_overwriting_inputs(args.output, args.input, args.model, sidecar_file)
    options = {k: getattr(args, k, None) or POINT_DEFAULTS[k] for k in POINT_OPTIONS}
    device = pick_device(options["device"])
    factor = unit_factor(args.unit, args.to_metres)
    try:
        spg = read_sidecar(args.model).get("kind") == SPG_KIND
    except ModelFileError as exc:
        raise ConfigError(str(exc)) from None
    model, sidecar = _load(args.model, load_spg_model if spg else load_point_model)
    if "imported" in sidecar:   # pcss import-model: what the labels and coordinates mean
        imported = sidecar["imported"]
        print(f"pcss predict: note: {args.model} is {imported['source']}'s {imported['config']}: classes of "
              f"{imported['dataset_class']}, coordinates taken as {imported['frame']}", file=sys.stderr)
    if args.threads:
        torch.set_num_threads(args.threads)
    table = io.read(args.input, args.format)
    if table.num_rows == 0:
        raise CloudFormatError(args.input, "the cloud has no points")
    note = unstated_unit_note(io.metadata(table).get("unit"), factor, unit=args.unit, to_metres=args.to_metres,
                              source=args.input)
    if note:
        print(note, file=sys.stderr)
    names = list(sidecar["class_names"])
    las_out = io.infer_format(args.output) == "las"
    if las_out and len(names) > 256:
        raise ConfigError(f"{args.model}: {len(names)} classes do not fit a LAS classification (0..255): "
                          "write Parquet or PLY")
    cloud, notes = model_cloud(table, sidecar, to_metres=factor, threads=args.threads,
                               colours=options["colours"], source=args.input)
    for note in notes:
        print(f"pcss predict: note: {note}", file=sys.stderr)
    start = time.perf_counter()
    if spg:
        print(f"pcss predict: partitioning {len(cloud)} points into superpoints ...", file=sys.stderr, flush=True)
        labels, info = label_cloud(model, sidecar, cloud, threads=args.threads or 1, device=device,
                                   progress=_partition_progress)
        how = (f"{info['superpoints']} superpoints and {info['superedges']} superedges, "
               f"{info['draws']} draws")
    else:
        cfg = _sampling(sidecar, args.threads)
        with PassProgress(cfg.threshold) as progress:
            labels, info = predict_split(model, cloud, cfg, device=device, progress=progress)
        how = f"{info['passes']} passes over {info['subsampled_points']} grid-subsampled points"
    seconds = time.perf_counter() - start
    column = "class" if las_out else args.column
    out = with_labels(table, labels, column, names, {
        "model": str(args.model), "network": sidecar["architecture"]["network"],
        "subset": sidecar.get("subset"), "columns": list(sidecar["columns"]), "device": str(device),
        "seconds": round(seconds, 3), **info})
    if las_out:   # the input's own classification stays beside the prediction, as extra bytes
        io.write(out, args.output, classification=column)
    else:
        io.write(out, args.output)
    counts = np.bincount(labels, minlength=len(names))
    classes = ", ".join(f"{i} {n} ({c})" for i, (n, c) in enumerate(zip(names, counts)))
    print(f"{args.output}: {info['points']} points labelled by {sidecar['architecture']['network']} "
          f"{sidecar.get('subset_label') or sidecar.get('subset') or ''} ({how}; {device}, {seconds:.1f} s); "
          f"{'classification' if las_out else column} = class index: {classes}")


def _partition_progress(iteration: int, components: int, energy: float) -> None:
    """One line per cut pursuit iteration (a large file's partition takes minutes)."""
    print(f"pcss predict: cut pursuit iteration {iteration}: {components} superpoints, energy {energy:.6g}",
          file=sys.stderr, flush=True)


def _load(path, load_point_model):
    """The model and its sidecar; ConfigError naming the file for anything unusable."""
    try:
        model, sidecar = load_point_model(path)
    except ValueError as exc:   # ModelFileError, another kind of model: the message names the file
        text = str(exc)
        hint = "" if "not a point network model" not in text else (
            " (a range-image model labels scans: pcss label-frames)" if "range-image" in text else
            " (pcss predict takes a classic .pcssmodel or a point-network .safetensors)")
        raise ConfigError(f"{exc}{hint}") from None
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: its sidecar does not describe a point network ({exc!r} missing "
                          "or malformed)") from None
    except RuntimeError as exc:   # weights of another architecture than the sidecar says
        raise ConfigError(f"{path}: the weights do not fit the sidecar's architecture ({exc})") from None
    missing = [k for k in ("columns", "sampling", "feature_scaling", "class_names") if k not in sidecar]
    if missing:
        raise ConfigError(f"{path}: its sidecar lacks {missing}")
    return model, sidecar


def _sampling(sidecar: Mapping[str, Any], threads: int | None):
    import os
    from dataclasses import replace

    from pcss.points.data import SamplingConfig

    return replace(SamplingConfig.from_dict(sidecar["sampling"]), workers=threads or os.cpu_count() or 1)
