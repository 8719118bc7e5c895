"""PLY (binary and ASCII) to and from canonical tables, with plyfile.

The default field map recognises the CloudCompare export of Toronto-3D (``scalar_Label`` etc.,
the label stored as a float) and the Paris-CARLA-3D fields (``semantic`` -> label, ``instance``);
``fields`` overrides it. Every other numeric vertex property passes through under its own name.

Files written here carry two header comments: ``pcss-columns`` (each column's dtype, so reading
restores dtypes the compact PLY types cannot express, e.g. int64) and ``pcss-metadata`` (the
table's metadata). Such a file is read with the identity field map, so a round trip is exact.
Both are checked when read (a file can be edited): ``pcss-columns`` must list every vertex
property once, each with a numeric dtype that holds its values exactly; ``pcss-metadata`` must
be a table's metadata (``pcss.io.own_metadata``). A fault is an error naming the file and comment.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
import plyfile
import pyarrow as pa

from pcss.errors import CloudFormatError
from pcss.io import write_errors
from pcss.io.atomic import atomic_path
from pcss.io.canonical import COLUMN_TYPES, make_table, metadata
from pcss.io.own_metadata import checked_metadata

# canonical column -> PLY property names that mean it, first match wins.
DEFAULT_FIELDS: dict[str, tuple[str, ...]] = {
    "x": ("x",), "y": ("y",), "z": ("z",),
    "red": ("red", "diffuse_red"), "green": ("green", "diffuse_green"), "blue": ("blue", "diffuse_blue"),
    "intensity": ("intensity", "scalar_Intensity", "scalar_intensity"),
    "gps_time": ("gps_time", "scalar_GPSTime", "scalar_GpsTime"),
    "scan_angle": ("scan_angle", "scalar_ScanAngleRank", "scan_angle_rank"),
    "label": ("label", "scalar_Label", "semantic"),
    "instance": ("instance", "scalar_Instance"),
}
_COLUMNS_COMMENT = "pcss-columns "
_METADATA_COMMENT = "pcss-metadata "
# Compact PLY integer types, tried smallest first.
_INT_TYPES = ("u1", "i1", "u2", "i2", "u4", "i4")
_EXACT_DOUBLE = 2 ** 53
# The dtypes ``pcss-columns`` may give a property: numpy's names of the numeric types (numpy
# before 2.0 names its boolean ``bool_``).
_STORED_DTYPES = frozenset({"bool", "bool_", *(f"{k}{b}" for k in ("int", "uint") for b in (8, 16, 32, 64)),
                            "float16", "float32", "float64"})
_PARSE_ERRORS = (plyfile.PlyParseError, ValueError, OSError, EOFError, IndexError, KeyError, TypeError)


def read_ply(path: str | Path, fields: Mapping[str, str | None] | None = None, **spec: Any) -> pa.Table:
    """Read the vertex element of a PLY file into a canonical table.

    `fields` maps canonical names to PLY property names (None drops the default for that name);
    a property named there but absent from the file raises CloudFormatError.
    """
    path = Path(path)
    if spec:
        raise CloudFormatError(path, f"unknown PLY read option(s) {sorted(spec)}")
    vertex, comments = _vertex(path)
    names = [p.name for p in vertex.properties if isinstance(p, plyfile.PlyProperty)
             and not isinstance(p, plyfile.PlyListProperty)]
    dtypes, stored_meta = _own_comments(path, comments, names)
    mapping = _field_map(path, names, fields, own=dtypes is not None)
    columns = _columns(path, vertex, names, mapping, dtypes or {})
    meta = {**stored_meta, "source": str(path)}
    return make_table(columns, meta, source=path)


def _vertex(path: Path) -> tuple[plyfile.PlyElement, list[str]]:
    if path.stat().st_size == 0:
        raise CloudFormatError(path, "empty file (no PLY header)")
    _check_counts(path)
    try:
        data = plyfile.PlyData.read(str(path))  # binary bodies are memory-mapped, then copied
    except _PARSE_ERRORS as exc:
        raise CloudFormatError(path, f"not a readable PLY file ({exc})") from exc
    if "vertex" not in data:
        elements = [e.name for e in data.elements]
        raise CloudFormatError(path, f"PLY file has no 'vertex' element (elements: {elements})")
    return data["vertex"], list(data.comments)


def _check_counts(path: Path) -> None:
    """CloudFormatError when the header's element counts need more bytes than the file holds
    after it. plyfile allocates each element's rows from its count before it reads them (ASCII,
    or binary with list properties): a count of 10^12 is a MemoryError before the first row."""
    with open(path, "rb") as stream:
        try:
            header = plyfile.PlyData._parse_header(stream)
        except _PARSE_ERRORS as exc:
            raise CloudFormatError(path, f"not a readable PLY file ({exc})") from exc
        body = path.stat().st_size - stream.tell()
    needed = 0
    for element in header.elements:
        row = _least_row_bytes(element, header.text)
        needed += element.count * row
        if needed > body + header.text:   # the last ASCII row may end without its line end
            raise CloudFormatError(path, f"not a readable PLY file (truncated, or a false header: it says "
                                         f"{element.count} {element.name!r} rows of at least {row} bytes each, "
                                         f"and the file holds {body} bytes after the header)")


def _least_row_bytes(element: plyfile.PlyElement, text: bool) -> int:
    """The fewest bytes a row of ``element`` takes: each value's binary size (a list's, its
    length's), or in ASCII one character and a separator per value; at least 1."""
    if text:
        return max(1, 2 * len(element.properties))
    sizes = [np.dtype(p.len_dtype if isinstance(p, plyfile.PlyListProperty) else p.val_dtype).itemsize
             for p in element.properties]
    return max(1, sum(sizes))


def _own_comments(path: Path, comments: list[str],
                  names: list[str]) -> tuple[dict[str, str] | None, dict[str, Any]]:
    """The dtypes and metadata a pcss writer left in the header (None, {} for other files),
    checked: a comment that starts with pcss's marker is pcss's, and any fault in it is an error."""
    columns = _one_comment(path, comments, _COLUMNS_COMMENT)
    text = _one_comment(path, comments, _METADATA_COMMENT)
    dtypes = None if columns is None else _stored_dtypes(path, columns, names)
    meta = {} if text is None else checked_metadata(text, path, _where(_METADATA_COMMENT))
    return dtypes, {k: v for k, v in meta.items() if k not in ("source", "points")}


def _where(marker: str) -> str:
    return f"header comment {marker.strip()!r}"


def _one_comment(path: Path, comments: list[str], marker: str) -> str | None:
    """The text after ``marker`` of the one comment whose first word it is (None: no such
    comment). The first word decides: plyfile strips the space after it when the text is empty."""
    word = marker.strip()
    texts = [line[len(word):].lstrip() for line in comments if line.split(maxsplit=1)[:1] == [word]]
    if len(texts) > 1:   # which one would hold? pcss writes each once
        raise CloudFormatError(path, f"{_where(marker)}: appears {len(texts)} times, pcss writes it once")
    return texts[0] if texts else None


def _stored_dtypes(path: Path, text: str, names: list[str]) -> dict[str, str]:
    """``pcss-columns``: ``NAME:DTYPE`` for each vertex property, every property exactly once
    and nothing else (as the writer lists them), each a numeric dtype."""
    dtypes: dict[str, str] = {}
    for item in text.split():
        name, _, dtype = item.rpartition(":")   # a name may hold ':', a dtype does not
        problem = _dtype_entry_problem(item, name, dtype, names, dtypes)
        if problem:
            raise CloudFormatError(path, f"{_where(_COLUMNS_COMMENT)}: {problem}")
        dtypes[name] = dtype
    missing = [n for n in names if n not in dtypes]
    if missing:
        raise CloudFormatError(path, f"{_where(_COLUMNS_COMMENT)}: does not list the vertex "
                                     f"propert{'y' if len(missing) == 1 else 'ies'} {missing}")
    return dtypes


def _dtype_entry_problem(item: str, name: str, dtype: str, names: list[str],
                         seen: dict[str, str]) -> str | None:
    if not name:
        return f"{item!r} is not NAME:DTYPE"
    if name in seen:
        return f"lists {name!r} twice"
    if name not in names:
        return f"lists {name!r}, which is not a vertex property of the file (properties: {names})"
    if dtype not in _STORED_DTYPES:
        return f"gives {name!r} the dtype {dtype!r}, not one of {sorted(_STORED_DTYPES)}"
    return None


def _field_map(path: Path, names: list[str], fields: Mapping[str, str | None] | None,
               own: bool) -> dict[str, str]:
    """canonical column -> PLY property, from the defaults (or identity) and `fields`."""
    if own:
        mapping = {n: n for n in names}
    else:
        mapping = {}
        for canonical, candidates in DEFAULT_FIELDS.items():
            hit = next((c for c in candidates if c in names), None)
            if hit is not None:
                mapping[canonical] = hit
        if "label" not in mapping and "class" in names:  # a plain 'class' is the file's label
            mapping["label"] = "class"
    for canonical, prop in (fields or {}).items():
        if prop is not None and prop not in names:
            raise CloudFormatError(
                path, f"field map names {canonical!r} -> PLY property {prop!r}, which the file does "
                      f"not have (vertex properties: {names})")
        mapping = {k: v for k, v in mapping.items() if k != canonical and v != prop}
        if prop is not None:
            mapping[canonical] = prop
    return mapping


def _columns(path: Path, vertex: plyfile.PlyElement, names: list[str], mapping: dict[str, str],
             dtypes: dict[str, str]) -> dict[str, np.ndarray]:
    by_property = {prop: canonical for canonical, prop in mapping.items()}
    columns: dict[str, np.ndarray] = {}
    for prop in names:  # file order, so a written table reads back in its own column order
        name = by_property.get(prop, prop)
        if name in columns or (prop not in by_property and name in mapping):
            raise CloudFormatError(path, f"PLY property {prop!r} clashes with the field map {mapping}")
        values = np.asarray(vertex[prop])
        values = values.astype(values.dtype.newbyteorder("="))
        _check_integral(path, prop, name, values)
        columns[name] = _restored(path, prop, values, dtypes[name]) if name in dtypes else values
    return columns


def _restored(path: Path, prop: str, values: np.ndarray, dtype: str) -> np.ndarray:
    """``values`` as the dtype ``pcss-columns`` gives: only one that holds every value exactly
    (it restores a dtype PLY lacks, such as int64 stored as float64; it never changes values)."""
    with np.errstate(invalid="ignore", over="ignore"):
        restored = values.astype(dtype)
        exact = np.array_equal(restored.astype(values.dtype), values, equal_nan=values.dtype.kind == "f")
    if not exact:
        raise CloudFormatError(path, f"{_where(_COLUMNS_COMMENT)}: gives {prop!r} the dtype {dtype}, "
                                     f"which does not hold its values ({values.dtype})")
    return restored


def _check_integral(path: Path, prop: str, name: str, values: np.ndarray) -> None:
    # CloudCompare stores labels as floats; a fractional one means the wrong field was mapped.
    target = COLUMN_TYPES.get(name)
    if target is None or not pa.types.is_integer(target) or values.dtype.kind != "f":
        return
    bad = ~np.isfinite(values) | (values != np.round(values))
    if bad.any():
        raise CloudFormatError(path, f"PLY property {prop!r} (read as {name!r}) holds {int(bad.sum())} "
                                     f"non-integer value(s), e.g. {values[bad][0]}")


def write_ply(table: pa.Table, path: str | Path, binary: bool = True, pcss_comments: bool = True) -> None:
    """Write a canonical table as a PLY vertex element, with compact but exact property types.

    `pcss_comments=False` leaves out the two pcss header comments, so the file reads like a
    third-party export (the default field map applies on reading; dtypes are the compact ones).
    """
    path = Path(path)
    # a PLY header is ASCII text, one word per name: plyfile fails on anything else deep inside
    bad = [name for name in table.column_names
           if not name or not (name.isascii() and name.isprintable()) or any(c.isspace() for c in name)]
    if bad:
        raise CloudFormatError(path, f"PLY property names must be printable ASCII without whitespace: "
                                     f"{[b[:60] for b in bad[:5]]}")
    arrays = [(name, _compact(path, name, table.column(name).to_numpy())) for name in table.column_names]
    data = np.empty(table.num_rows, dtype=[(name, values.dtype) for name, values in arrays])
    for name, values in arrays:
        data[name] = values
    dtypes = " ".join(f"{name}:{table.schema.field(name).type.to_pandas_dtype().__name__}"
                      for name in table.column_names)
    meta = {k: v for k, v in metadata(table).items() if k not in ("source", "points")}
    comments = [_COLUMNS_COMMENT + dtypes, _METADATA_COMMENT + json.dumps(meta, sort_keys=True)]
    if not pcss_comments:
        comments = []
    element = plyfile.PlyElement.describe(data, "vertex")
    ply = plyfile.PlyData([element], text=not binary, byte_order="<", comments=comments)
    with atomic_path(path) as tmp, write_errors(path, "PLY"):
        if binary:
            ply.write(str(tmp))
        else:  # plyfile formats ASCII row by row (slow); pandas writes exact shortest reprs
            with open(tmp, "w", encoding="ascii", newline="\n") as stream:
                stream.write(ply.header + "\n")
                pd.DataFrame({name: values for name, values in arrays}).to_csv(
                    stream, sep=" ", header=False, index=False, lineterminator="\n")


def _compact(path: Path, name: str, values: np.ndarray) -> np.ndarray:
    """The smallest PLY type that holds `values` exactly (PLY has no 64-bit integers)."""
    if values.dtype.kind in "iu":
        low, high = (int(values.min()), int(values.max())) if values.size else (0, 0)
        for code in _INT_TYPES:
            info = np.iinfo(code)
            if info.min <= low and high <= info.max:
                return values.astype(code)
        if -_EXACT_DOUBLE <= low and high <= _EXACT_DOUBLE:
            return values.astype("f8")
        raise CloudFormatError(path, f"column {name!r} has integers too large for PLY ({low}..{high})")
    single = values.astype("f4")
    if np.array_equal(single.astype(values.dtype), values, equal_nan=True):
        return single
    return values.astype("f8")
