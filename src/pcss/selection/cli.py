"""``pcss rank``: score the columns of any feature table against a label column.

    pcss rank FEATURES.parquet --label class --method ig,chi2,relieff,rf --out scores.json

Scores every column but the label (or those ``--features`` names) and writes a scores document
(``pcss.results.ranking``: ``{"format": "pcss-scores", "format_version": 1, "scores": {method ->
{feature -> score}}}``). The label may come from a row-aligned cloud tile
(``--labels-from TILE.parquet``) when the feature table has none; scorer settings come from a
subsets config (``--config``) or the scorers' defaults.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pcss.errors import CloudFormatError, ConfigError
from pcss.io.atomic import refuse_overwriting_inputs
from pcss.io.inputs import column_name, comma_list, input_file
from pcss.selection.config import load_subsets_config
from pcss.selection.data import feature_columns
from pcss.selection.files import write_scores_json
from pcss.selection.scorers import MAX_SEED, SCORERS, score


def add_rank_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``rank`` on a subparsers object; the parsed args' ``run`` is :func:`run_rank`."""
    p = subparsers.add_parser("rank", help="score features against a label (IG, Chi², ReliefF, RF importance)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("features", help="feature table (Parquet)")
    p.add_argument("--label", required=True, help="class column (in the table, or in --labels-from)")
    p.add_argument("--method", default="ig,chi2,relieff,rf",
                   help=f"comma-separated scorers out of {','.join(SCORERS)} (default: all)")
    p.add_argument("--out", required=True, help="scores JSON to write")
    p.add_argument("--features", dest="columns", help="comma-separated columns to score (default: all but the label)")
    p.add_argument("--labels-from", help="row-aligned cloud tile holding the label column")
    p.add_argument("--ignore-class", type=int, help="class id to leave out (e.g. -1)")
    p.add_argument("--config", help="subsets config whose scorer settings to use (path or dataset name)")
    p.add_argument("--seed", type=int, help=f"seed for the sampling scorers (relieff, rf): 0 to {MAX_SEED}")
    p.add_argument("--jobs", type=int, default=1, help="threads for relieff's kd-tree queries and the forest")
    p.set_defaults(run=run_rank)
    return p


def _read_table(path: str, columns: list[str] | None = None) -> pa.Table:
    input_file(path)
    try:
        schema = pq.read_schema(path)
        missing = [c for c in columns or [] if c not in schema.names]
        if missing:
            raise CloudFormatError(path, f"no column(s) {missing} (has {schema.names})")
        return pq.read_table(path, columns=columns)
    except (pa.ArrowInvalid, OSError) as exc:
        raise CloudFormatError(path, f"not a readable Parquet file ({exc})") from exc


def _settings(args: argparse.Namespace, methods: list[str]) -> dict[str, dict]:
    configured = load_subsets_config(args.config).scorers if args.config else {}
    settings = {m: dict(configured.get(m) or {}) for m in methods}
    for m in methods:
        if m == "relieff":
            settings[m]["workers"] = args.jobs
        if m == "rf":
            settings[m]["jobs"] = args.jobs
        if args.seed is not None and m in ("relieff", "rf"):
            settings[m]["seed"] = args.seed
    return settings


def _check_ignore_class(ignore: int | None, classes: pa.ChunkedArray) -> None:
    """ConfigError unless ``--ignore-class`` is a value the label column can hold: one it cannot
    (99999999999999999999 in int32) leaves out nothing, silently."""
    kind = classes.type
    if ignore is None or not pa.types.is_integer(kind):
        return
    info = np.iinfo(kind.to_pandas_dtype())
    if not info.min <= ignore <= info.max:
        raise ConfigError(f"--ignore-class: {ignore} does not fit the label column ({kind}: {info.min}..{info.max})")


def run_rank(args: argparse.Namespace) -> None:
    refuse_overwriting_inputs(args.out, args.features, args.labels_from,
                              args.config if args.config and Path(args.config).suffix else None)
    if args.seed is not None and not 0 <= args.seed <= MAX_SEED:
        raise ConfigError(f"--seed: a seed from 0 to {MAX_SEED}, got {args.seed}")
    methods = comma_list("--method", args.method)
    unknown = [m for m in methods if m not in SCORERS]
    if unknown:
        raise ConfigError(f"--method: unknown scorer(s) {unknown}; known: {list(SCORERS)}")
    column_name("--label", args.label)
    columns = comma_list("--features", args.columns, columns=True) if args.columns is not None else None
    if args.labels_from:
        table = _read_table(args.features, columns)
        classes = _read_table(args.labels_from, [args.label]).column(args.label)
        if len(classes) != table.num_rows:
            raise CloudFormatError(args.labels_from, f"{len(classes)} labels for {table.num_rows} feature rows "
                                                     f"in {args.features}")
    else:
        table = _read_table(args.features, None if columns is None else [*columns, args.label])
        if args.label not in table.column_names:
            raise CloudFormatError(args.features, f"no label column {args.label!r} (has {table.column_names})")
        classes = table.column(args.label)
    columns = columns or feature_columns(table, exclude=[args.label])
    _check_ignore_class(args.ignore_class, classes)
    rankings = score(table, classes.to_numpy(zero_copy_only=False), methods, _settings(args, methods),
                     columns=columns, ignore_class=args.ignore_class, source=args.features)
    write_scores_json(args.out, rankings)
    first = next(iter(rankings.values()))
    print(f"{args.out}: {len(columns)} features scored by {','.join(methods)} on {first.points} points "
          f"({first.undefined} with undefined features and {first.ignored} ignored left out)", file=sys.stderr)
