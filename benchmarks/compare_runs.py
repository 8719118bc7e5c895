"""Two workflow runs' results/ compared file by file (issue 25: fewer jobs, no result changed).

    .venv/bin/python benchmarks/compare_runs.py BEFORE_WORKDIR AFTER_WORKDIR

Every file under results/ byte for byte; where the bytes differ, JSON, SVG and torch checkpoints
are compared again without wall-clock times and matplotlib's random ids (the rules of the SLURM
check, .ci/slurm/check_slurm_run.py, which this reuses), and a model file's header likewise.
Tables whose cells are timings (Table 2.9) are compared without their time columns. Prints
each class of file and every file that differs in content; exit status 1 when any does.
"""
from __future__ import annotations

import argparse
import csv
import importlib.util
import io
import json
import sys
import zipfile
from pathlib import Path

_CHECK = Path(__file__).resolve().parents[1] / ".ci" / "slurm" / "check_slurm_run.py"
_spec = importlib.util.spec_from_file_location("check_slurm_run", _CHECK)
check = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check)


def _model_header(path: Path):
    """A .pcssmodel's parts without timings: its header JSON and the other members' bytes."""
    try:
        with zipfile.ZipFile(path) as z:
            return {n: (check.without_timings(json.loads(z.read(n))) if n.endswith(".json") else z.read(n))
                    for n in sorted(z.namelist())}
    except zipfile.BadZipFile:
        return None


def _table_without_times(path: Path, text: str):
    """A timing table (Table 2.9: seconds per classifier) without its cells, else None."""
    if "table_2_9" not in path.name:
        return None
    if path.suffix == ".csv":
        rows = list(csv.reader(io.StringIO(text)))
        return [rows[0]] + [r[:1] for r in rows[1:]] if rows else rows
    return [line.split("|")[1] if "|" in line else "" for line in text.splitlines()]


def normalised(path: Path):
    if path.suffix == ".pcssmodel":
        return _model_header(path)
    if path.suffix in (".csv", ".md", ".tex"):
        return _table_without_times(path, path.read_text())
    return check.normalised(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    args = ap.parse_args(argv)
    ref, differ, one_side, timing, real = check.classify(args.before / "results", args.after / "results", normalised)
    only = [f"{p} (only {'before' if p in ref else 'after'})" for p in one_side]
    print(f"{len(ref)} files before, {len(ref) - len(differ)} byte-identical, "
          f"{len(timing)} equal but for timings, {len(real)} differ in content, {len(only)} in one run only")
    kinds: dict[str, int] = {}
    for p in timing:
        kinds[Path(p).suffix] = kinds.get(Path(p).suffix, 0) + 1
    if timing:
        print("equal but for timings, by kind: " + ", ".join(f"{k} {n}" for k, n in sorted(kinds.items())))
    for p in only + real:
        print(f"  DIFFERS: {p}")
    return 1 if only or real else 0


if __name__ == "__main__":
    sys.exit(main())
