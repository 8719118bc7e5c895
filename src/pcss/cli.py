"""`pcss` command line: inspect and convert point clouds (later stages add their commands here).

Start-up is kept light: this module imports only argparse-level things, and a subcommand's
module (numpy, pyarrow, numba kernels, scipy, scikit-learn...) is imported only when that
subcommand runs. ``main`` builds the full sub-parser of the one subcommand named on the
command line; the others are listed by name and help only.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import sys
import warnings
from typing import Callable, Sequence

from pcss import __version__
from pcss.errors import CloudFormatError, ConfigError


def _info(args: argparse.Namespace) -> None:
    import json

    import numpy as np

    from pcss import io

    table = io.read(args.input, args.format)
    print(f"{args.input}: {table.num_rows} points")
    for field in table.schema:
        print(f"  {field.name}: {field.type}")
    if "label" in table.column_names:
        ids, counts = np.unique(table.column("label").to_numpy(), return_counts=True)
        print("  labels: " + ", ".join(f"{i}: {c}" for i, c in zip(ids, counts)))
    print(json.dumps(io.metadata(table), indent=1, sort_keys=True))


def _convert(args: argparse.Namespace) -> None:
    from pcss import io
    from pcss.io.atomic import refuse_overwriting_inputs
    from pcss.schema import parse_json

    refuse_overwriting_inputs(args.output, args.input)
    _refuse_writing_over_labels(args)
    # bounded in size and depth: json's recursive parser ends in RecursionError near 1,000 levels
    spec = parse_json(args.spec, "--spec") if args.spec else {}
    if not isinstance(spec, dict):
        raise ConfigError(f"--spec: expected a JSON object of reader options, got {args.spec[:80]}")
    try:
        table = io.read(args.input, args.format, offset=args.offset, unit=args.unit, **spec)
    except (CloudFormatError, ConfigError):
        raise
    except (TypeError, ValueError) as exc:
        if not spec:
            raise
        # the options go to the format's reader as given: one it cannot take is their mistake
        raise ConfigError(f"--spec: reader options {args.spec} do not fit {args.input} ({exc})") from None
    io.write(table, args.output, args.output_format)
    print(f"{args.output}: {table.num_rows} points")


def _refuse_writing_over_labels(args: argparse.Namespace) -> None:
    """A scan written as KITTI gets its .label beside it or in its labels/ folder
    (``write_kitti``): that file may not be the input or the input scan's own labels."""
    from pathlib import Path

    from pcss import io
    from pcss.io.atomic import refuse_overwriting
    from pcss.io.kitti import label_path_for

    if (args.output_format or io.infer_format(args.output)) != "kitti":
        return
    source = Path(args.input)
    refuse_overwriting([label_path_for(Path(args.output))],
                       [source, *(label_path_for(p) for p in (source, source.resolve()))])


def _offset(text: str) -> float:
    """``--offset``: a finite number within the bound a metadata offset has (an offset of 1e300
    turns every coordinate into the same number)."""
    import math

    from pcss.io.own_metadata import MAX_OFFSET

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and abs(value) <= MAX_OFFSET):
        raise argparse.ArgumentTypeError(f"an offset from -{MAX_OFFSET:g} to {MAX_OFFSET:g}, got {text}")
    return value


def _formats() -> list[str]:
    from pcss.io import FORMATS   # a plain table: pcss.io imports no array library up front

    return sorted(FORMATS)


def _add_info(sub) -> None:
    info = sub.add_parser("info", help=COMMANDS["info"][0])
    info.add_argument("input")
    info.add_argument("--format", choices=_formats())
    info.set_defaults(run=_info)


def _add_convert(sub) -> None:
    conv = sub.add_parser("convert", help=COMMANDS["convert"][0])
    conv.add_argument("input")
    conv.add_argument("output")
    conv.add_argument("--format", choices=_formats(), help="input format (default: from the extension)")
    conv.add_argument("--output-format", choices=_formats())
    conv.add_argument("--offset", type=_offset, nargs=3, metavar=("X", "Y", "Z"),
                      help="subtract this offset (each at most 1e9 in size)")
    conv.add_argument("--unit", help="record this coordinate unit in the metadata")
    conv.add_argument("--spec", help='reader options as JSON, e.g. \'{"columns": ["x","y","z","label"]}\'')
    conv.set_defaults(run=_convert)


def _run_features(args: argparse.Namespace) -> None:
    from pcss.features.cli import run_features   # numba kernels: only when features run

    run_features(args)


def _add_features(sub) -> None:
    """``pcss features``; defined here, not in pcss.features.cli, because importing anything
    in the pcss.features package loads numba and the compiled kernels."""
    from pcss.io.units import UNITS_TO_METRES

    p = sub.add_parser(
        "features", help=COMMANDS["features"][0],
        description="Columns are named {feature}_r{radius} (radius specs), {feature}_k{k} (kNN) "
                    "or {feature}_m{m} (minimum count), plus neighbours_* counts; NaN where a "
                    "feature is undefined (too few neighbours). Only the features asked for "
                    "(--features) are computed.")
    p.add_argument("input")
    p.add_argument("output", help=".parquet: the feature table; .las/.laz/.ply: the cloud plus the features")
    p.add_argument("--radii", type=float, nargs="+", metavar="R", help="sphere radii in metres, e.g. 0.5 1 2")
    p.add_argument("--knn", type=int, metavar="K", help="the K nearest neighbours (with --max-dist)")
    p.add_argument("--min-count", type=int, metavar="M", help="at least M neighbours, grown from --max-dist")
    p.add_argument("--max-dist", type=float, metavar="D", help="search distance for --knn / --min-count (m)")
    p.add_argument("--features", nargs="+", help="feature names (default: every geometric feature)")
    p.add_argument("--unit", choices=sorted(UNITS_TO_METRES), default="m",
                   help="unit of the input coordinates (default metres)")
    p.add_argument("--format", choices=_formats(), help="input format (default: from the extension)")
    p.add_argument("--threads", type=int, help="threads (default: all cores)")
    p.set_defaults(run=_run_features)


def _from(module: str, function: str) -> Callable:
    """A sub-parser builder living in ``module``, imported only when called."""
    def add(sub) -> None:
        getattr(importlib.import_module(module), function)(sub)
    return add


_PREDICT = """Label a cloud with a trained model. MODEL is either kind:

- a classic model (Chapter 2): a .pcssmodel written by the workflow's train rule;
- a RandLA-Net model (Chapter 4): a .safetensors whose JSON sidecar beside it (the same name
  with .json) says "kind": "point network" (pcss trained it, or `pcss import-model` wrote it
  from a published Open3D-ML checkpoint).

The options marked "(classic models only)" or "(point-network models only)" apply to one kind;
given with a model of the other kind they are an error (exit 2), not silently ignored.
"""


def _add_predict(sub) -> None:
    """``pcss predict``: one command for both kinds of model; the classic and the point-network
    options come from their stages' cli modules (torch is imported only when a model runs)."""
    from pcss.classic import cli as classic
    from pcss.points import cli as points

    p = sub.add_parser("predict", help=COMMANDS["predict"][0], formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="\n\n".join((_PREDICT, "Classic models\n--------------\n\n" + classic.__doc__,
                                                 "RandLA-Net models\n-----------------\n\n" + points.__doc__)))
    classic.add_predict_arguments(
        p, only=" (classic models only)",
        model_help="model file: a classic .pcssmodel, or a RandLA-Net .safetensors (with its .json sidecar)")
    points.add_point_arguments(p, only=" (point-network models only)")
    # An option of one kind is "not given" (None) until the model's kind is known (_predict).
    own = {d: p.get_default(d) for d in (*classic.CLASSIC_OPTIONS, *points.POINT_OPTIONS)}
    p.set_defaults(run=_predict, predict_defaults=own, **{d: None for d in own})


def _model_kind(model: str) -> str:
    """ "point network" for a torch model file (a .safetensors, or a model whose sidecar says so),
    else "classic". A .safetensors of another kind goes to the point path, which refuses it
    naming the file; nothing is loaded here (the sidecar is read as JSON; ``_predict`` has
    checked that it is a regular file, if it is there)."""
    from pathlib import Path

    from pcss.schema import parse_json

    path = Path(model)
    if path.suffix == ".safetensors":
        return "point network"
    try:   # bounded: a hostile sidecar beside a classic model must not exhaust the stack
        doc = parse_json(path.with_suffix(".json").read_bytes(), str(path.with_suffix(".json")))
    except (OSError, ValueError):
        return "classic"
    return "point network" if isinstance(doc, dict) and doc.get("kind") == "point network" else "classic"


def _predict(args: argparse.Namespace) -> None:
    from pathlib import Path

    from pcss.classic import cli as classic
    from pcss.io.inputs import column_name, input_file, optional_input_file
    from pcss.points import cli as points

    # before either kind opens them: a named pipe would hang the read, a folder fail inside it
    input_file(args.model, cloud=False)
    optional_input_file(Path(args.model).with_suffix(".json"), cloud=False)
    column_name("--column", args.column)
    kind = _model_kind(args.model)
    own, other, other_kind = ((points.POINT_OPTIONS, classic.CLASSIC_OPTIONS, "classic") if kind == "point network"
                              else (classic.CLASSIC_OPTIONS, points.POINT_OPTIONS, "point-network"))
    wrong = ["--" + d.replace("_", "-") for d in other if getattr(args, d, None) is not None]
    if wrong:
        raise ConfigError(f"{', '.join(wrong)}: for {other_kind} models only; {args.model} is a {kind} model")
    for d in own:
        if getattr(args, d) is None:
            setattr(args, d, args.predict_defaults[d])
    (points.run_predict_points if kind == "point network" else classic.run_predict)(args)


# name -> (help in the command list, builder of the full sub-parser)
COMMANDS: dict[str, tuple[str, Callable]] = {
    "info": ("point count, columns, label histogram and metadata of a cloud", _add_info),
    "convert": ("convert between LAS/LAZ, PLY, SemanticKITTI, text and Parquet tiles", _add_convert),
    "features": ("per-point geometric features (Parquet, or LAS/PLY with extra fields)", _add_features),
    "rank": ("score features against a label (IG, Chi², ReliefF, RF importance)",
             _from("pcss.selection.cli", "add_rank_parser")),
    "predict": ("label a cloud with a trained classic model (Chapter 2) or RandLA-Net model (Chapter 4)",
                _add_predict),
    "label-frames": ("label LiDAR frames (.bin) with a trained range-image model (Chapter 3)",
                     _from("pcss.range.cli", "add_label_frames_parser")),
    "import-model": ("a published Open3D-ML RandLA-Net checkpoint as a pcss model (for pcss predict)",
                     _from("pcss.points.import_cli", "add_import_model_parser")),
}


def build_parser(commands: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The ``pcss`` parser: full sub-parsers for ``commands`` (default: every command, which
    imports every subcommand's module), the others by name and help only."""
    parser = argparse.ArgumentParser(prog="pcss", description=__doc__.split("\n\n")[0])
    parser.add_argument("--version", action="version", version=f"pcss {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (help_text, add) in COMMANDS.items():
        if commands is None or name in commands:
            add(sub)
        else:
            sub.add_parser(name, help=help_text)
    return parser


def _named(argv: Sequence[str]) -> list[str]:
    """The subcommand on the command line (the first word that is not an option), if any."""
    word = next((a for a in argv if not a.startswith("-")), None)
    return [word] if word in COMMANDS else []


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A Python warning as one line, ``pcss: warning: MESSAGE``: the default shows the source
    file, line number and code line of wherever inside pcss or a library it was raised."""
    text = " ".join(str(message).split())
    print(f"pcss: warning: {text}", file=sys.stderr if file is None else file)


def main(argv: Sequence[str] | None = None) -> int:
    # the warnings' display is set for this call only: a caller of main() (a test) keeps its own
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        return _main(argv)


def _main(argv: Sequence[str] | None) -> int:
    own = argv is None   # this process's own command line (the console script, python -m)
    argv = sys.argv[1:] if argv is None else list(argv)
    named = _named(argv)
    process = own and named == ["features"]   # settings of the process itself (see below)
    if process:
        gc.set_threshold(*_THRESHOLDS)
    args = build_parser(named).parse_args(argv)
    if process:
        # numpy's OpenBLAS starts a thread per core on import, which then spins: 0.04-0.06 s of
        # CPU and 0.03 s of numpy's import (fresh processes, 2 pairs); the command has no BLAS
        # work. Set before numpy is imported (pcss.features.cli imports it).
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        from pcss.features.cli import prepare_process

        prepare_process(args)
    try:
        return _run(args)
    finally:
        if process:
            gc.freeze()


# A `pcss features` process runs with few garbage collections: numba's import, initialisation and
# cache loads make some 120,000 long-lived objects, which Python's default thresholds (700, 10,
# 10) scan 273 times in a features run (0.10-0.15 s; 0.03 s with these thresholds, one
# collection, the same peak memory; a first run that compiles the kernels: 1.0 -> 0.4 s, +15 MB),
# and the interpreter's teardown scans once more unless they are frozen at the end (0.20-0.26 s
# -> 0.03 s); its other settings: pcss.features.cli.prepare_process. Only for the process's own
# command line: a caller of main() keeps its collector, environment and imports as they were.
_THRESHOLDS = (100_000, 50, 50)


# Counts several commands take (--threads: features, predict, label-frames; --jobs: rank), checked
# once for all of them: 0 or a negative number would mean "all cores", "all but one" or an error
# deep inside numba, scikit-learn, scipy or torch, depending on the command; a huge one overflows
# their C ints. 1024: more cores than a machine pcss runs on has.
_COUNT_OPTIONS = ("threads", "jobs")
MAX_THREADS = 1024


def _check_counts(args: argparse.Namespace) -> None:
    for dest in _COUNT_OPTIONS:
        value = getattr(args, dest, None)
        if value is not None and not 1 <= value <= MAX_THREADS:
            raise ConfigError(f"--{dest}: a number of threads from 1 to {MAX_THREADS}, got {value}")


def _run(args: argparse.Namespace) -> int:
    try:
        _check_counts(args)
        args.run(args)
    except (CloudFormatError, ConfigError) as exc:
        print(f"pcss: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:   # an output folder, a read-only file, a full disk: name the file
        where = exc.filename or "pcss"
        print(f"pcss: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
