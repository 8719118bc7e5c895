"""The per-class point count table of converted datasets (core points only, so none counts twice)."""

from __future__ import annotations

import csv
import io as _io
from collections import Counter
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from pcss.io.atomic import atomic_path
from pcss.io.canonical import metadata
from pcss.io.tiles import core_mask, tile_paths

FIELDS = ["dataset", "split", "label", "label_name", "class", "class_name", "points"]


def class_counts(tiles_dir: str | Path, dataset: str, split: str) -> list[dict]:
    """Rows of FIELDS: one per (native label, experiment class) pair found in a split's tiles."""
    counts: Counter = Counter()
    meta: dict = {}
    for path in tile_paths(tiles_dir):
        present = set(pq.read_schema(path).names)
        table = pq.read_table(path, columns=[c for c in ("label", "class", "core") if c in present])
        meta = meta or metadata(table)
        core = core_mask(table)
        n = int(core.sum())
        label = table.column("label").to_numpy()[core] if "label" in table.column_names else np.full(n, -1)
        cls = table.column("class").to_numpy()[core] if "class" in table.column_names else np.full(n, -1)
        pairs, freq = np.unique(np.stack([label, cls]), axis=1, return_counts=True)
        counts.update({(int(a), int(b)): int(c) for (a, b), c in zip(pairs.T, freq)})
    native = meta.get("native_classes") or {}
    names = meta.get("class_names") or []
    rows = []
    for (label, cls), n in sorted(counts.items()):
        rows.append({
            "dataset": dataset, "split": split, "label": label, "label_name": native.get(str(label), ""),
            "class": cls, "class_name": names[cls] if 0 <= cls < len(names) else "(ignored)", "points": n,
        })
    return rows


def write_summary(rows: list[dict], csv_path: str | Path, md_path: str | Path) -> None:
    buf = _io.StringIO()
    writer = csv.DictWriter(buf, FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    with atomic_path(csv_path) as tmp:
        tmp.write_text(buf.getvalue())
    lines = ["| " + " | ".join(FIELDS) + " |", "|" + "---|" * len(FIELDS)]
    lines += ["| " + " | ".join(str(r[f]) for f in FIELDS) + " |" for r in rows]
    totals = Counter()
    for r in rows:
        totals[(r["dataset"], r["split"])] += r["points"]
    lines += ["", "| dataset | split | points |", "|---|---|---|"]
    lines += [f"| {d} | {s} | {n} |" for (d, s), n in sorted(totals.items())]
    with atomic_path(md_path) as tmp:
        tmp.write_text("# Points per class per dataset and split\n\n" + "\n".join(lines) + "\n")
