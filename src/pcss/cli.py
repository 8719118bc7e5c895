"""`pcss` command line: inspect and convert point clouds (later stages add their commands here)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Sequence

import numpy as np

from pcss import __version__, io
from pcss.classic.cli import add_predict_parser
from pcss.errors import CloudFormatError, ConfigError
from pcss.io.atomic import refuse_overwriting_inputs
from pcss.features.cli import add_features_parser
from pcss.selection.cli import add_rank_parser


def _info(args: argparse.Namespace) -> None:
    table = io.read(args.input, args.format)
    print(f"{args.input}: {table.num_rows} points")
    for field in table.schema:
        print(f"  {field.name}: {field.type}")
    if "label" in table.column_names:
        ids, counts = np.unique(table.column("label").to_numpy(), return_counts=True)
        print("  labels: " + ", ".join(f"{i}: {c}" for i, c in zip(ids, counts)))
    print(json.dumps(io.metadata(table), indent=1, sort_keys=True))


def _convert(args: argparse.Namespace) -> None:
    refuse_overwriting_inputs(args.output, args.input)
    try:
        spec = json.loads(args.spec) if args.spec else {}
    except ValueError as exc:
        raise ConfigError(f"--spec: not valid JSON ({exc})") from None
    if not isinstance(spec, dict):
        raise ConfigError(f"--spec: expected a JSON object of reader options, got {args.spec}")
    table = io.read(args.input, args.format, offset=args.offset, unit=args.unit, **spec)
    io.write(table, args.output, args.output_format)
    print(f"{args.output}: {table.num_rows} points")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pcss", description=__doc__)
    parser.add_argument("--version", action="version", version=f"pcss {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    info = sub.add_parser("info", help="point count, columns, label histogram and metadata of a cloud")
    info.add_argument("input")
    info.add_argument("--format", choices=sorted(io.FORMATS))
    info.set_defaults(run=_info)

    conv = sub.add_parser("convert", help="convert between LAS/LAZ, PLY, SemanticKITTI, text and Parquet tiles")
    conv.add_argument("input")
    conv.add_argument("output")
    conv.add_argument("--format", choices=sorted(io.FORMATS), help="input format (default: from the extension)")
    conv.add_argument("--output-format", choices=sorted(io.FORMATS))
    conv.add_argument("--offset", type=float, nargs=3, metavar=("X", "Y", "Z"), help="subtract this offset")
    conv.add_argument("--unit", help="record this coordinate unit in the metadata")
    conv.add_argument("--spec", help='reader options as JSON, e.g. \'{"columns": ["x","y","z","label"]}\'')
    conv.set_defaults(run=_convert)

    add_features_parser(sub)
    add_rank_parser(sub)
    add_predict_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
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
