"""``pcss predict MODEL IN OUT``: label a cloud with a trained Chapter 2 model.

    pcss predict results/models/autzen/r1.5/rf.pcssmodel my_cloud.laz labelled.laz --unit foot

Reads any cloud ``pcss.io.read`` reads (LAS/LAZ, PLY, text, Parquet tiles...), computes exactly
the features the model was trained on (its neighbourhood and feature list, stored in the model
file), predicts every point and writes OUT:

- LAS/LAZ: the input's points and fields, the LAS classification set from the prediction
  (the LAS codes stored with the model, e.g. building 6 / vegetation 5 / ground 2; the class
  index with ``--codes index``), an extra-bytes field ``predicted`` (1 = classified by the
  model, 0 = filled from the nearest classified point because its features were undefined) and
  the input's own classification kept as the extra-bytes field ``label``;
- Parquet / PLY: the same columns, the prediction under ``--column`` (default ``class``).

A model trained with a per-cloud normalisation (experiment option ``normalisation:
per_cloud_zscore`` or ``per_cloud_minmax``) scales the features with the statistics of IN as a
whole, as the workflow scaled each split: a point's label then depends on the cloud it is
labelled in (its extent and its mix of classes), so label whole files, not cut-outs of them.
A model with ``height_above_ground`` (experiment option ``height: above_ground``) fits a ground
model to IN as a whole, with the settings it was trained with, as the workflow fitted each
split's: the same holds (a cut-out without its surrounding ground gets other heights).

Coordinates are taken as metres unless ``--unit`` or ``--to-metres`` says otherwise (the
model's radii are metres; Autzen's file is in feet: ``--unit foot``). Loading a model
file executes nothing it names outside a fixed list of trusted types (see
``pcss.classic.model_io``); an older ``.joblib`` model (format 1, a pickle) is refused unopened:
retrain it.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys

from pcss.errors import CloudFormatError, ConfigError


# The options only a classic model uses (argparse dests); ``pcss predict`` with another kind of
# model refuses them (see pcss.cli).
CLASSIC_OPTIONS = ("codes", "fill", "undefined_code")


def add_predict_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``predict`` on a subparsers object; the parsed args' ``run`` is :func:`run_predict`."""
    p = subparsers.add_parser("predict", help="label a cloud with a trained classic model (Chapter 2)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_predict_arguments(p)
    p.set_defaults(run=run_predict)
    return p


def add_predict_arguments(p: argparse.ArgumentParser, *, model_help: str | None = None,
                          only: str = "") -> argparse.ArgumentParser:
    """The arguments of the classic ``predict`` on ``p``: MODEL IN OUT, the options every model
    kind reads (--format, --unit, --to-metres, --column, --threads) and the classic ones
    (``CLASSIC_OPTIONS``), whose help ends with ``only`` (e.g. " (classic models only)")."""
    from pcss import io
    from pcss.io.units import UNITS_TO_METRES

    p.add_argument("model", help=model_help or "model file (.pcssmodel) written by the workflow's train rule")
    p.add_argument("input", help="cloud to label")
    p.add_argument("output", help="labelled cloud (.las/.laz, .parquet, .ply)")
    p.add_argument("--format", choices=sorted(io.FORMATS), help="input format (default: from the extension)")
    p.add_argument("--unit", choices=sorted(UNITS_TO_METRES),
                   help="unit of the input coordinates (default metres)")
    p.add_argument("--to-metres", type=_metres_per_unit, metavar="F",
                   help="metres per coordinate unit, 1e-6 to 1e6 (overrides --unit)")
    p.add_argument("--column", default="class", help="name of the prediction column (Parquet / PLY; "
                   "LAS output always puts it in the classification)")
    p.add_argument("--codes", choices=("auto", "las", "index"), default="auto",
                   help="LAS codes stored with the model, or class indices (auto: codes when stored)" + only)
    p.add_argument("--fill", choices=("nearest", "none"), default="nearest",
                   help="points with undefined features: class of the nearest classified point "
                        "(default), or --undefined-code" + only)
    p.add_argument("--undefined-code", type=int,
                   help="value for unclassified points with --fill none (default 1 = ASPRS "
                        "unclassified with LAS codes; -1 with indices, 255 in a LAS file)" + only)
    p.add_argument("--threads", type=int, help="threads for features and prediction (default: all cores)")
    return p


# Metres per coordinate unit, from a micrometre to a thousand kilometres: far beyond any unit
# a cloud is stored in (mm, feet, m, km). Past them every point's neighbourhood at the model's
# radii (metres) holds it alone (1e300) or the whole cloud (1e-300): no point classified, exit 0.
TO_METRES = (1e-6, 1e6)


def _metres_per_unit(text: str) -> float:
    """``--to-metres``: a positive, finite factor within ``TO_METRES`` (inf or nan makes every
    coordinate undefined)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"metres per coordinate unit must be positive and finite, got {text}")
    low, high = TO_METRES
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f"metres per coordinate unit must be from {low:g} to {high:g}, got {text}")
    return value


def _check_undefined_code(code: int | None, las_out: bool) -> None:
    """ConfigError unless ``--undefined-code`` fits the output's class column: a LAS
    classification holds 0..255, the class column of a table is int32."""
    low, high, column = ((0, 255, "a LAS classification") if las_out
                         else (-2 ** 31, 2 ** 31 - 1, "an int32 class column"))
    if code is not None and not low <= code <= high:
        raise ConfigError(f"--undefined-code: {code} does not fit {column} ({low}..{high})")


def run_predict(args: argparse.Namespace) -> None:
    from pcss import io
    from pcss.classic.apply import predict_cloud, with_prediction
    from pcss.io.units import unit_factor, unstated_unit_note
    from pcss.classic.model_io import load_model
    from pcss.io.atomic import refuse_overwriting_inputs

    logging.basicConfig(level=logging.WARNING)
    refuse_overwriting_inputs(args.output, args.input, args.model)
    las_out = io.infer_format(args.output) == "las"
    _check_undefined_code(args.undefined_code, las_out)
    try:
        saved = load_model(args.model)
    except ValueError as exc:            # names the file already
        raise ConfigError(str(exc)) from exc
    except OSError as exc:
        raise ConfigError(f"{args.model}: cannot load the model ({exc})") from exc
    factor = unit_factor(args.unit, args.to_metres)
    cloud = io.read(args.input, args.format)
    if cloud.num_rows == 0:
        raise CloudFormatError(args.input, "the cloud has no points")
    note = unstated_unit_note(io.metadata(cloud).get("unit"), factor, unit=args.unit, to_metres=args.to_metres,
                              source=args.input)
    if note:
        print(note, file=sys.stderr)
    undefined = args.undefined_code
    # class indices' -1 does not fit a LAS classification: unclassified points (--fill none, or
    # no point with defined features to fill from) get 255 there
    if undefined is None and las_out and (args.codes == "index" or not saved.metadata.get("las_codes")):
        undefined = 255
    result = predict_cloud(saved, cloud, to_metres=factor, threads=args.threads, fill=args.fill,
                           codes=args.codes, undefined_code=undefined)
    column = "class" if las_out else args.column
    table = with_prediction(cloud, result, column, las=las_out)
    if las_out:
        # the input's own classification stays beside the prediction, as extra bytes
        io.write(table, args.output, classification=column)
    else:
        io.write(table, args.output)
    c = result.counts
    print(f"{args.output}: {c['points']} points, {c['predicted']} classified by the model, "
          f"{c['filled_nearest']} filled from the nearest, {c['unclassified']} unclassified "
          f"({result.code_kind} codes; classes {', '.join(result.class_names)})")
