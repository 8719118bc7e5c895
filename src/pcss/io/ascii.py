"""Whitespace or CSV text point clouds: Oakland ``.xyz_label_conf``, Vaihingen ``.pts``, any text.

Parsing uses pandas' C parser (fast, exact float64 parsing). Every problem (wrong column count,
non-numeric or missing values, NaN coordinates, empty file) is a CloudFormatError naming the
file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
import pyarrow as pa

from pcss.errors import CloudFormatError
from pcss.io.canonical import COORDINATES, make_table

OAKLAND_COLUMNS = ("x", "y", "z", "label", "confidence")
VAIHINGEN_COLUMNS = ("x", "y", "z", "intensity", "return_number", "number_of_returns", "label")
_SKIP = (None, "skip", "null")


def read_oakland(path: str | Path) -> pa.Table:
    """CMU Oakland 3-D: ``x y z label confidence`` per line, ``#`` lines skipped; metres."""
    return _read_spec(Path(path), list(OAKLAND_COLUMNS), None, 0, "#", unit="m")


def read_vaihingen(path: str | Path) -> pa.Table:
    """ISPRS Vaihingen ``.pts``/``.pts.gz``: X Y Z Intensity return_number number_of_returns [label]."""
    path = Path(path)
    values = _parse(path, None, 0, "#")
    if values.shape[1] not in (6, 7):
        raise CloudFormatError(path, f"expected 6 or 7 columns (X Y Z Intensity return_number "
                                     f"number_of_returns [label]), found {values.shape[1]}")
    return _table(path, values, list(VAIHINGEN_COLUMNS[: values.shape[1]]), "m")


def read_text(path: str | Path, columns: Sequence[str | None] | None = None,
              delimiter: str | None = None, skip_rows: int = 0, comment: str | None = "#") -> pa.Table:
    """Read a text cloud whose columns are named by `columns` (None/"skip"/"null" drops one).

    `delimiter` None means any run of whitespace; `skip_rows` header lines are skipped first.
    The file must have exactly len(columns) columns.
    """
    return _read_spec(Path(path), columns, delimiter, skip_rows, comment, unit=None)


def _read_spec(path: Path, columns: Sequence[str | None] | None, delimiter: str | None,
               skip_rows: int, comment: str | None, unit: str | None) -> pa.Table:
    if not columns:
        raise CloudFormatError(path, "a text cloud needs a column spec (columns=[...] naming each column)")
    names = [None if c in _SKIP else str(c) for c in columns]
    kept = [n for n in names if n is not None]
    if len(set(kept)) != len(kept):
        raise CloudFormatError(path, f"column spec names a column twice: {list(columns)}")
    values = _parse(path, delimiter, skip_rows, comment)
    if values.shape[1] != len(names):
        raise CloudFormatError(path, f"the column spec names {len(names)} columns {list(columns)}, "
                                     f"the file has {values.shape[1]}")
    return _table(path, values, names, unit)


def _parse(path: Path, delimiter: str | None, skip_rows: int, comment: str | None) -> np.ndarray:
    """All rows as a float64 (rows, columns) array; pandas errors become CloudFormatError."""
    if path.stat().st_size == 0:
        raise CloudFormatError(path, "empty file (no points)")
    try:
        frame = pd.read_csv(path, sep=r"\s+" if delimiter is None else delimiter, header=None,
                            skiprows=skip_rows, comment=comment, dtype=np.float64, engine="c",
                            compression="infer")
    except pd.errors.EmptyDataError as exc:
        raise CloudFormatError(path, "empty file (no points)") from exc
    except pd.errors.ParserError as exc:
        raise CloudFormatError(path, f"wrong column count: {str(exc).strip()}") from exc
    except (ValueError, TypeError) as exc:
        raise CloudFormatError(path, f"non-numeric value ({exc})") from exc
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise CloudFormatError(path, f"unreadable text file ({exc})") from exc
    if frame.shape[0] == 0:
        raise CloudFormatError(path, "empty file (no points)")
    return frame.to_numpy(dtype=np.float64)


def _table(path: Path, values: np.ndarray, names: list[str | None], unit: str | None) -> pa.Table:
    columns = {}
    for i, name in enumerate(names):
        if name is None:
            continue
        missing = np.isnan(values[:, i])
        if missing.any():  # a short line reads as NaN too, hence "missing or NaN"
            kind = "coordinates" if name in COORDINATES else "values"
            raise CloudFormatError(
                path, f"{int(missing.sum())} point(s) have missing or NaN {name} {kind} "
                      f"(first at data row {int(np.argmax(missing)) + 1})")
        columns[name] = values[:, i]
    meta = {"source": str(path)}
    if unit is not None:
        meta["unit"] = unit
    return make_table(columns, meta, source=path)
