"""The metadata pcss writes into its own files, read back as untrusted input.

pcss records a table's metadata in every file it writes (the Parquet schema key ``pcss``, the
PLY header comment ``pcss-metadata``, the metadata of LAS's ``pcss`` VLR) and later acts on it:
the offset is added to coordinates, the unit scales them, the ``las`` entry sets the scales and
offsets of a LAS written from the table. A file can be edited, damaged or crafted, so what
comes back is checked before any of it is used: JSON bounded in size and depth
(``pcss.schema.parse_json``), an object, and each key pcss gives a meaning of the type and
length it must have. Other keys pass through (within the bounds). Every failure is a
CloudFormatError naming the file and the key.

The checks are small functions of a value that return the problem (a phrase) or None; the
format modules and ``pcss.features.sets`` build their own documents' checks from them.
"""

from __future__ import annotations

import base64
import binascii
import datetime as dt
import math
import re
import reprlib
from typing import Any, Callable, Mapping

from pcss.errors import CloudFormatError
from pcss.io.units import UNITS_TO_METRES
from pcss.schema import parse_json

Check = Callable[[Any], "str | None"]

# A table's metadata as the Parquet schema key, an in-memory table's or a PLY's comment says it.
METADATA_WHERE = "metadata (schema key 'pcss')"
KNOWN_UNITS = ("unknown", *UNITS_TO_METRES)
MAX_NAME = 255          # characters of a column name
MAX_CLASSES = 65536
GEOTIFF_RECORDS = ("34735", "34736", "34737")   # GeoKeyDirectory, doubles, ASCII params
MAX_VLR_BYTES = 65535
# The bound of a table's ``offset`` (the model sidecars' too), in the cloud's units: UTM and
# state-plane coordinates are below 1e8. Commands add it back to the coordinates (pcss predict,
# the height feature), whose float64 steps then exceed metres: at 1e300 every point of a cloud
# becomes the same number.
MAX_OFFSET = 1e9


def _brief(value: Any) -> str:
    """A short repr for a message (a value can be megabytes long)."""
    short = reprlib.Repr()
    short.maxstring = short.maxother = 40
    short.maxlist = short.maxdict = 4
    short.maxlevel = 2
    return short.repr(value)


# ----------------------------------------------------------------------------- reading

def parse_object(raw: str | bytes, source: Any, where: str) -> dict[str, Any]:
    """``raw`` (what the file stores under ``where``) as a JSON object, bounded in size and depth;
    CloudFormatError naming ``source`` and ``where`` otherwise."""
    doc = parse_json(raw, where, error=lambda problem: CloudFormatError(source, problem))
    if not isinstance(doc, dict):
        raise CloudFormatError(source, f"{where}: expected a JSON object, got {_brief(doc)}")
    return doc


def checked_metadata(raw: str | bytes, source: Any, where: str = METADATA_WHERE) -> dict[str, Any]:
    """A table's metadata parsed from ``raw`` and checked (``check_metadata``)."""
    meta = parse_object(raw, source, where)
    check_metadata(meta, source, where)
    return meta


def check_metadata(meta: Any, source: Any, where: str, key: str | None = None) -> None:
    """CloudFormatError naming ``source``, ``where`` and the key when a known key of a table's
    metadata has the wrong type or length (``key``: where the metadata is inside ``where``)."""
    problem = fields(TABLE_FIELDS)(meta)
    if problem is not None:
        raise CloudFormatError(source, f"{where}: {problem if key is None else keyed(key, problem)}")


# ----------------------------------------------------------------------------- checks

def fields(spec: Mapping[str, Check]) -> Check:
    """An object whose keys named in ``spec`` (each optional) pass their checks; a problem
    names the key path (``las.scales must be ...``)."""
    def check(value: Any) -> str | None:
        if not isinstance(value, dict):
            return f"must be a JSON object, got {_brief(value)}"
        for key, sub in spec.items():
            problem = sub(value[key]) if key in value else None
            if problem is not None:
                return keyed(key, problem)
        return None
    return check


def keyed(key: str, problem: str) -> str:
    """``problem`` of the value under ``key``: ``offset must ...``, ``las.scales must ...``."""
    return f"{key}{' ' if problem.startswith('must') else '.'}{problem}"


def optional(check: Check) -> Check:
    """``check``, or null."""
    return lambda value: None if value is None else check(value)


def string(max_length: int | None = None, pattern: str | None = None) -> Check:
    """A string (at most ``max_length`` characters; matching ``pattern``, when given)."""
    def check(value: Any) -> str | None:
        if not isinstance(value, str):
            return f"must be a string, got {_brief(value)}"
        if max_length is not None and len(value) > max_length:
            return f"must be at most {max_length} characters, got {len(value)}"
        if pattern is not None and not re.fullmatch(pattern, value):
            return f"must match {pattern}, got {_brief(value)}"
        return None
    return check


def strings(max_items: int, max_length: int = MAX_NAME) -> Check:
    """A list of at most ``max_items`` strings of at most ``max_length`` characters."""
    item = string(max_length)

    def check(value: Any) -> str | None:
        if not isinstance(value, list) or len(value) > max_items:
            return f"must be a list of at most {max_items} strings, got {_brief(value)}"
        bad = next((v for v in value if item(v) is not None), None)
        return None if bad is None else f"must hold strings of at most {max_length} characters, got {_brief(bad)}"
    return check


def integer(low: int | None = None, high: int | None = None) -> Check:
    """An integer (not a boolean) in ``low..high`` (either end open when None)."""
    span = f" in {low}..{high}" if None not in (low, high) else \
        f" >= {low}" if low is not None else f" <= {high}" if high is not None else ""

    def check(value: Any) -> str | None:
        if isinstance(value, bool) or not isinstance(value, int) \
                or (low is not None and value < low) or (high is not None and value > high):
            return f"must be an integer{span}, got {_brief(value)}"
        return None
    return check


def boolean(value: Any) -> str | None:
    return None if isinstance(value, bool) else f"must be true or false, got {_brief(value)}"


def json_object(value: Any) -> str | None:
    return None if isinstance(value, dict) else f"must be a JSON object, got {_brief(value)}"


def numbers(count: int, positive: bool = False, bound: float | None = None) -> Check:
    """A list of ``count`` finite numbers (each > 0 with ``positive``; |v| <= ``bound``)."""
    what = f"{count} {'positive ' if positive else ''}finite numbers" + \
        ("" if bound is None else f" of at most {bound:g} in size")

    def check(value: Any) -> str | None:
        ok = isinstance(value, list) and len(value) == count and all(
            _finite(v) and (v > 0 or not positive) and (bound is None or abs(v) <= bound) for v in value)
        return None if ok else f"must be {what}, got {_brief(value)}"
    return check


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _source(value: Any) -> str | None:
    return None if value is None or isinstance(value, (str, dict)) else \
        f"must be a string or an object, got {_brief(value)}"


def _class_names(value: Any) -> str | None:
    """The classes' names in id order, or (a raw cloud's) native id -> name."""
    names = list(value.values()) if isinstance(value, dict) else value
    if strings(MAX_CLASSES)(names) is None:
        return None
    return (f"must be a list of names or an object of id -> name (at most {MAX_CLASSES} strings of at "
            f"most {MAX_NAME} characters), got {_brief(value)}")


def _unit(value: Any) -> str | None:
    return None if value in KNOWN_UNITS and isinstance(value, str) else \
        f"must be one of {list(KNOWN_UNITS)}, got {_brief(value)}"


def _iso_date(value: Any) -> str | None:
    try:
        dt.date.fromisoformat(value)
    except (TypeError, ValueError):
        return f"must be a date as YYYY-MM-DD, got {_brief(value)}"
    return None


def _geotiff(value: Any) -> str | None:
    """GeoTIFF key records: record id -> base64 of at most a VLR's bytes."""
    if not isinstance(value, dict) or not set(value) <= set(GEOTIFF_RECORDS):
        return f"must be an object with keys among {list(GEOTIFF_RECORDS)}, got {_brief(value)}"
    for record, data in value.items():
        try:
            size = len(base64.b64decode(data, validate=True))
        except (TypeError, ValueError, binascii.Error):
            return f"{record} must be base64 text, got {_brief(data)}"
        if size > MAX_VLR_BYTES:
            return f"{record} must hold at most the {MAX_VLR_BYTES} bytes of a LAS VLR, holds {size}"
    return None


# What ``pcss.io.las`` keeps of a LAS file to write it again as it was (its writer acts on each).
LAS_FIELDS: dict[str, Check] = {
    "version": string(pattern=r"1\.[0-4]"),
    "point_format": integer(0, 10),
    # The source file's header values, whatever they are (a LAS file may hold coordinates near
    # 1e308, offset alike). pcss.io.las's writer uses them only where they hold the cloud: a
    # step no coarser than its own coarsest and the coordinates within 32 bits of it (so that no
    # offset can collapse the points); otherwise it picks its own, as for a table of no file.
    "scales": numbers(3, positive=True),
    "offsets": numbers(3),
    "creation_date": optional(_iso_date),
    "global_encoding": integer(0, 65535),
    "geotiff": _geotiff,
}

# The keys of a table's metadata that pcss gives a meaning (pcss.io.canonical's docstring).
TABLE_FIELDS: dict[str, Check] = {
    "dataset": optional(string(MAX_NAME)),
    "source": _source,   # a file name; a feature table's: its cloud's keys
    "unit": _unit,
    "offset": numbers(3, bound=MAX_OFFSET),
    "crs": optional(string()),
    "class_names": optional(_class_names),
    "native_classes": optional(json_object),
    "ignore_class": optional(integer()),
    "points": integer(0),
    "las": fields(LAS_FIELDS),
    "tile": json_object,
    "completeness": json_object,
}
