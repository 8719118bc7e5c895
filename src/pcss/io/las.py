"""LAS/LAZ (1.2-1.4, every point format) to and from canonical tables, with laspy.

Reading applies scale/offset (float64 coordinates), maps the standard dimensions onto the
canonical columns (classification -> ``label``), passes extra-bytes dimensions through under
their own names, detects the coordinate unit from the GeoTIFF keys or the WKT VLR (no pyproj),
and keeps the file's scales/offsets/point format/version under metadata ``las`` so that writing
a read table reproduces the integer coordinates exactly.

Writing is deterministic (fixed creation date, no wall clock) and atomic. A small ``pcss`` VLR
records which column became the classification and the table's metadata, so a table written
and read back comes out identical (for example ``class`` predictions beside a ``label``
extra-bytes column, which CloudCompare shows as a scalar field). Reading checks that record as
untrusted input (``_stored``): another program's record under the same user id is ignored, a
faulty one of pcss's is an error naming the file and the key.
"""

from __future__ import annotations

import datetime as dt
import base64
import json
import re
import warnings
from pathlib import Path
from typing import Any, Iterator

import laspy
import numpy as np
import pyarrow as pa

from pcss.errors import CloudFormatError
from pcss.io import write_errors
from pcss.io.atomic import atomic_path
from pcss.io.canonical import (COLUMN_TYPES, DEFAULT_METADATA, check_coordinates, coordinates,
                                make_table, metadata, numpy_values)
from pcss.io.own_metadata import GEOTIFF_RECORDS, MAX_NAME, check_metadata, parse_object
from pcss.io.tiles import RESERVED

# Standard LAS dimensions that are canonical columns under the same name.
_DIRECT = ("intensity", "return_number", "number_of_returns", "gps_time", "red", "green", "blue", "nir")
# LAS 1.4 formats 6-10 store the scan angle in units of 0.006 degree; canonical is degrees.
_SCAN_ANGLE_STEP = 0.006
_FIXED_DATE = dt.date(2000, 1, 1)
_PCSS_VLR = ("pcss", 1)
# How pcss's own VLR is told from another program's record under the same (unregistered) user
# id: pcss has always written the description "pcss columns". A record with pcss's user and
# record ids but another description is another program's: it is ignored, with a warning, and
# the file reads as a plain LAS. A record with all three claims to be pcss's: any fault in it
# (not JSON, not an object, a key of the wrong type) is an error naming the file and the key.
_PCSS_DESCRIPTION = "pcss columns"
_PCSS_WHERE = "pcss VLR (user id 'pcss', record 1)"
_PCSS_KEYS = ("classification", "metadata")
# The columns the LAS classification may be read into and written from: the label columns, or
# a column of no canonical meaning (a prediction named by the user). Never a canonical column of
# another meaning (x, intensity, gps_time...): the classification would take that column's place.
_CLASSIFICATION_COLUMNS = ("label", "class")
# laspy's own names of the fields of every point format: the raw records (X, Y, Z, bit_fields,
# raw_classification, classification_flags) and the dimensions and bit fields it reads out of
# them (classification, synthetic, user_data, point_source_id...). A column of the same name
# cannot be an extra-bytes dimension (laspy fails inside: "field 'X' occurs more than once", or
# it writes into the bits of the standard field), nor the classification's column (it would
# take that field's place).
_LAS_FIELD_NAMES = frozenset(name for fmt in map(laspy.PointFormat, range(11))
                             for name in (*fmt.dimension_names, *fmt.dtype().names))
_EXTRA_NAME_BYTES = 32   # an extra-bytes dimension's name (LAS 1.4, Table 24)
_GEOTIFF_RECORDS = tuple(map(int, GEOTIFF_RECORDS))
_MAX_VLR_BYTES = 65000
# Point formats each version may hold (LAS specifications 1.2, 1.3, 1.4).
_FORMATS_BY_VERSION = {"1.2": range(0, 4), "1.3": range(0, 6), "1.4": range(0, 11)}
# ProjLinearUnitsGeoKey values (EPSG unit codes) -> canonical unit names.
_EPSG_UNITS = {9001: "m", 9002: "foot", 9003: "us_survey_foot"}
_LINEAR_UNITS_KEY = 3076


# ----------------------------------------------------------------------------- reading

def read_las(path: str | Path, **spec: Any) -> pa.Table:
    """Read a whole LAS/LAZ file into a canonical table."""
    path = Path(path)
    header, points = _read_all(path, spec)
    return _table(path, header, points, _stored(path, header))


def xyz_las(path: str | Path, intensity: bool = False,
            **spec: Any) -> tuple[np.ndarray, np.ndarray | None, dict[str, Any]]:
    """``read_las``'s x, y, z as one (N, 3) float64 array, its intensity (float32; None if not
    asked for or not in the point format) and its metadata, without building the table.

    The values, checks and errors are ``read_las``'s: a file with a column whose canonical
    check could fail (extra bytes under a canonical or the classification's name) is read
    through ``read_las``. Saves the table's columns and their conversions (``pcss features``).
    """
    path = Path(path)
    header, points = _read_all(path, spec, mapped=True)
    stored = _stored(path, header)
    name = stored.get("classification", "label")
    extras = _extra_columns(points, header.point_format)
    if name not in (None, *_CLASSIFICATION_COLUMNS) or any(e in COLUMN_TYPES or e == name for e in extras):
        return coordinates(_table(path, header, points, stored), intensity)
    xyz = np.empty((len(points), 3))
    for i, axis in enumerate("xyz"):
        xyz[:, i] = _scaled(points, axis)
    check_coordinates(xyz.T, path)
    wanted = intensity and "intensity" in header.point_format.standard_dimension_names
    values = np.asarray(points["intensity"]).astype(COLUMN_TYPES["intensity"].to_pandas_dtype()) \
        if wanted else None
    meta = {**DEFAULT_METADATA, **_metadata(path, header, stored.get("metadata", {})),
            "points": len(points)}
    return xyz, values, meta


def iter_las(path: str | Path, chunk_points: int, **spec: Any) -> Iterator[pa.Table]:
    """Yield canonical tables of at most `chunk_points` rows, streaming (never the whole file)."""
    path = Path(path)
    _no_options(path, spec)
    with _open(path) as reader:
        _check_size(path, reader.header)
        stored = _stored(path, reader.header)
        chunks = _guard(path, lambda: reader.chunk_iterator(chunk_points))
        while True:
            points = _guard(path, lambda: next(chunks, None))
            if points is None:
                return
            yield _table(path, reader.header, points, stored)


def _read_all(path: Path, spec: dict, mapped: bool = False) -> tuple[laspy.LasHeader, Any]:
    """The header and every point of a LAS/LAZ file (checked: options, size, readability).

    ``mapped``: an uncompressed file's points are laspy's record over a read-only map of the
    file instead of a copy in memory (the same bytes; the pages are the file's cache, no
    fresh memory: 28 MB for the benchmark's 990,000 points); for a caller that copies what it
    needs out before the record goes.
    """
    _no_options(path, spec)
    with _open(path) as reader:
        header = reader.header
        _check_size(path, header)
        if not (mapped and header.point_count and not header.are_points_compressed):
            return header, _guard(path, lambda: reader.read_points(header.point_count))
    data = _guard(path, lambda: np.memmap(path, dtype=header.point_format.dtype(), mode="r",
                                          offset=header.offset_to_point_data,
                                          shape=(header.point_count,)))
    return header, laspy.ScaleAwarePointRecord(data, header.point_format, header.scales, header.offsets)


def _no_options(path: Path, spec: dict) -> None:
    if spec:
        raise CloudFormatError(path, f"unknown LAS read option(s) {sorted(spec)}")


def _open(path: Path) -> laspy.LasReader:
    if path.stat().st_size == 0:
        raise CloudFormatError(path, "empty file (no LAS header)")
    return _guard(path, lambda: laspy.open(path))


def _guard(path: Path, action):
    """Run a laspy call, turning its exceptions into CloudFormatError naming the file."""
    try:
        return action()
    except CloudFormatError:
        raise
    except (laspy.LaspyException, ValueError, OSError, EOFError, RuntimeError) as exc:
        raise CloudFormatError(path, f"not a readable LAS/LAZ file ({exc})") from exc


def _check_size(path: Path, header: laspy.LasHeader) -> None:
    # laspy's own message for a short file ("buffer size must be a multiple...") says nothing
    # about truncation; uncompressed files can be checked against the header up front.
    if header.are_points_compressed:
        return
    needed = header.offset_to_point_data + header.point_count * header.point_format.size
    actual = path.stat().st_size
    held = max(actual - header.offset_to_point_data, 0) // header.point_format.size
    if actual < needed:
        raise CloudFormatError(
            path, f"truncated: the header says {header.point_count} points, the file holds {held}")
    # More whole records than the header counts (and no extended VLRs behind the points, which
    # LAS 1.4 may put there): reading the header's count would drop the rest without a word.
    evlrs = getattr(header, "start_of_first_evlr", 0) or 0
    if held > header.point_count and not evlrs:
        raise CloudFormatError(
            path, f"the header says {header.point_count} points but the file holds {held} point "
                  "records: its header is wrong (rewrite it, e.g. with lasinfo -repair)")


def _table(path: Path, header: laspy.LasHeader, points, stored: dict[str, Any]) -> pa.Table:
    columns = _standard_columns(points, header.point_format)
    name = stored.get("classification", "label")
    if name:
        columns[name] = np.asarray(points["classification"])
    for extra, values in _extra_columns(points, header.point_format).items():
        if extra in columns:
            raise CloudFormatError(path, f"extra-bytes dimension {extra!r} clashes with a standard column")
        columns[extra] = values
    return make_table(columns, _metadata(path, header, stored.get("metadata", {})), source=path)


def _standard_columns(points, fmt: laspy.PointFormat) -> dict[str, np.ndarray]:
    names = set(fmt.standard_dimension_names)
    columns = {axis: _scaled(points, axis) for axis in "xyz"}
    for name in _DIRECT:
        if name in names:
            columns[name] = np.asarray(points[name])
    if "scan_angle" in names:
        columns["scan_angle"] = np.asarray(points["scan_angle"], dtype=np.float64) * _SCAN_ANGLE_STEP
    elif "scan_angle_rank" in names:
        columns["scan_angle"] = np.asarray(points["scan_angle_rank"])
    return columns


def _scaled(points, axis: str) -> np.ndarray:
    """The coordinate ``axis`` in the file's unit: laspy's integer * scale + offset, float64."""
    return np.asarray(getattr(points, axis), dtype=np.float64)


def _extra_columns(points, fmt: laspy.PointFormat) -> dict[str, np.ndarray]:
    columns = {}
    for name in fmt.extra_dimension_names:
        values = np.asarray(points[name])
        if values.ndim == 1:
            columns[name] = values
        else:  # array-valued extra bytes (e.g. a 3-vector) become one column per element
            for i in range(values.shape[1]):
                columns[f"{name}_{i}"] = values[:, i]
    return columns


def _stored(path: Path, header: laspy.LasHeader) -> dict[str, Any]:
    """What a pcss writer recorded in its VLR, checked (empty for files from other software)."""
    records = [vlr for vlr in header.vlrs if (vlr.user_id, vlr.record_id) == _PCSS_VLR]
    ours = [vlr for vlr in records if vlr.description == _PCSS_DESCRIPTION]
    for other in (vlr for vlr in records if vlr.description != _PCSS_DESCRIPTION):
        warnings.warn(f"{path}: a VLR under pcss's user id 'pcss' (description {other.description!r}) "
                      "is not pcss's metadata: ignored, the file is read as a plain LAS", stacklevel=4)
    if len(ours) > 1:   # which one would hold? pcss writes one
        raise CloudFormatError(path, f"{_PCSS_WHERE}: {len(ours)} records, pcss writes one")
    return _checked_record(path, ours[0].record_data_bytes(), header.point_format) if ours else {}


def _checked_record(path: Path, raw: bytes, fmt: laspy.PointFormat) -> dict[str, Any]:
    """pcss's VLR: ``{"classification": column or null, "metadata": {...}}``, each key checked."""
    record = parse_object(raw, path, _PCSS_WHERE)
    unknown = sorted(set(record) - set(_PCSS_KEYS))
    if unknown or "classification" not in record:
        raise CloudFormatError(path, f"{_PCSS_WHERE}: must hold the keys {list(_PCSS_KEYS)} (classification "
                                     f"required), holds {sorted(record)}")
    problem = _classification_problem(record["classification"], fmt.extra_dimension_names)
    if problem:
        raise CloudFormatError(path, f"{_PCSS_WHERE}: classification {problem}")
    check_metadata(record.get("metadata", {}), path, _PCSS_WHERE, key="metadata")
    return record


def _classification_problem(name: Any, extra_bytes: Any = ()) -> str | None:
    """Why ``name`` cannot be the column of the LAS classification (None: it can)."""
    if name is None:   # the classification is no column (the writer wrote zeros)
        return None
    if not isinstance(name, str) or not 0 < len(name) <= MAX_NAME:
        return f"must be null or a column name of 1 to {MAX_NAME} characters, got {name!r:.60}"
    if name in COLUMN_TYPES and name not in _CLASSIFICATION_COLUMNS:
        return (f"names {name!r}, a canonical column of another meaning: the classification would "
                f"take its place (allowed: {list(_CLASSIFICATION_COLUMNS)} or a non-canonical name)")
    if name in _LAS_FIELD_NAMES or name in RESERVED:
        what = "a field of laspy's LAS point records" if name in _LAS_FIELD_NAMES else "a tile's own column"
        return (f"names {name!r}, {what}: the classification would take its place (allowed: "
                f"{list(_CLASSIFICATION_COLUMNS)} or another name)")
    if name in extra_bytes:
        return f"names {name!r}, which is also an extra-bytes dimension of the file"
    return None


def _metadata(path: Path, header: laspy.LasHeader, stored: dict[str, Any]) -> dict[str, Any]:
    meta = {k: v for k, v in stored.items() if k not in ("source", "points", "las")}
    wkt = _wkt(header)
    unit = _unit(header, wkt)
    if unit != "unknown" or "unit" not in meta:
        meta["unit"] = unit
    if wkt is not None:
        meta["crs"] = wkt
    meta["source"] = str(path)
    meta["las"] = {
        "version": str(header.version),
        "point_format": int(header.point_format.id),
        "scales": [float(s) for s in header.scales],
        "offsets": [float(o) for o in header.offsets],
        "creation_date": header.creation_date.isoformat() if header.creation_date else None,
        "global_encoding": int(header.global_encoding.value),
    }
    geotiff = _geotiff(header)
    if geotiff:
        meta["las"]["geotiff"] = geotiff
    return meta


def _geotiff(header: laspy.LasHeader) -> dict[str, str]:
    """The GeoTIFF key records (GeoKeyDirectory, doubles, ASCII) as base64, so that a LAS
    written from this cloud carries them again byte for byte."""
    out = {}
    for vlr in header.vlrs:
        if vlr.user_id == "LASF_Projection" and vlr.record_id in _GEOTIFF_RECORDS:
            out[str(vlr.record_id)] = base64.b64encode(vlr.record_data_bytes()).decode("ascii")
    return out


# ----------------------------------------------------------------------------- units

def _unit(header: laspy.LasHeader, wkt: str | None) -> str:
    """Coordinate unit from the GeoKeyDirectory (key 3076) or else the WKT; 'unknown' if neither."""
    for vlr in header.vlrs:
        for key in getattr(vlr, "geo_keys", None) or []:
            # tiff_tag_location 0 means the value is stored inline in value_offset.
            if key.id == _LINEAR_UNITS_KEY and key.tiff_tag_location == 0 and key.value_offset in _EPSG_UNITS:
                return _EPSG_UNITS[key.value_offset]
    return _wkt_unit(wkt) if wkt else "unknown"


def _wkt(header: laspy.LasHeader) -> str | None:
    for vlr in header.vlrs:
        if vlr.record_id == 2112 and vlr.user_id in ("LASF_Projection", "liblas"):
            text = vlr.record_data_bytes().decode("ascii", errors="replace").rstrip("\x00").strip()
            if text:
                return text
    return None


_WKT_UNIT = re.compile(r'(?:LENGTHUNIT|UNIT)\[\s*"([^"]*)"\s*,\s*([-+0-9.eE]+)')


def _wkt_unit(wkt: str) -> str:
    """The first linear unit in a WKT1/WKT2 string (angular units of the GEOGCS are skipped)."""
    for name, factor in _WKT_UNIT.findall(wkt):
        lowered, value = name.lower(), float(factor)
        if "degree" in lowered or "radian" in lowered or "grad" in lowered:
            continue
        if "us" in lowered.replace("_", " ").split() or "survey" in lowered or abs(value - 1200 / 3937) < 1e-9:
            return "us_survey_foot"
        if "foot" in lowered or "feet" in lowered or abs(value - 0.3048) < 1e-9:
            return "foot"
        if value == 1.0:
            return "m"
        return "unknown"
    return "unknown"


# ----------------------------------------------------------------------------- writing

def write_las(table: pa.Table, path: str | Path, classification: str | None = "class",
              point_format: int | None = None, version: str | None = None) -> None:
    """Write a canonical table as LAS (or LAZ, by the extension), byte-identical for equal input.

    `classification` names the column written as the LAS classification (``label`` is used when
    it is absent; no column, or None -> 0, every label column kept as extra bytes). Other non-standard columns become extra bytes. Point format
    and version default to the source file's (metadata ``las``), else 1.4 with a format that
    holds the table's colour/NIR. Scales/offsets come from the metadata when the coordinates fit
    them, else 0.001 with an offset rounded to whole units. Intensities that are not integers are
    stored rounded (values in [0, 1] scaled by 65535), the only lossy case.
    """
    path = Path(path)
    meta = metadata(table)
    source = None if classification is None else (
        classification if classification in table.column_names else (
            "label" if "label" in table.column_names else None))
    problem = _classification_problem(source)
    if problem:   # a file that its own reader would refuse
        raise CloudFormatError(path, f"the LAS classification column {problem}")
    version, fmt = _choose_format(path, table, meta.get("las") or {}, point_format, version)
    header = _header(path, table, meta, fmt, version, source)
    used = _standard_columns_used(table, header.point_format, source)
    extras = [name for name in table.column_names if name not in used]
    _check_extra_names(path, extras, header.point_format)
    if extras:
        params = [laspy.ExtraBytesParams(name=n, type=_numpy_type(table, n)) for n in extras]
        _write_guard(path, lambda: header.add_extra_dims(params))  # e.g. names over 32 bytes
    record = laspy.ScaleAwarePointRecord.zeros(table.num_rows, header=header)
    _fill_standard(path, table, record, header, source)
    for name in extras:
        record[name] = numpy_values(table.column(name))
    data = laspy.LasData(header=header, points=record)
    with atomic_path(path) as tmp:
        _write_guard(path, lambda: data.write(str(tmp), do_compress=path.suffix.lower() == ".laz"))


def _check_extra_names(path: Path, extras: list[str], fmt: laspy.PointFormat) -> None:
    """CloudFormatError naming the column when one cannot be an extra-bytes dimension: a name
    of one of the point format's own fields (``_LAS_FIELD_NAMES``; another format's, such as
    ``red`` in format 6, is free), or one that the 32 bytes of its record cannot hold. Refused,
    not renamed: a renamed column would come back under another name."""
    own = laspy.PointFormat(fmt.id)   # the standard fields alone, whatever was added to ``fmt``
    taken = {*own.dimension_names, *own.dtype().names}
    for name in extras:
        if name in taken:
            raise CloudFormatError(path, f"column {name!r} cannot be written to LAS (point format {fmt.id}): "
                                         "laspy names a field of the point records so; rename the column")
        if not name or len(name.encode("utf-8", "surrogateescape")) > _EXTRA_NAME_BYTES:
            raise CloudFormatError(path, f"column {name[:60]!r} cannot be written to LAS: an extra-bytes "
                                         f"dimension's name is 1 to {_EXTRA_NAME_BYTES} bytes (UTF-8)")


def _write_guard(path: Path, action) -> None:
    with write_errors(path, "LAS", laspy.LaspyException, ValueError, OverflowError, *_lazrs_errors()):
        action()


def _lazrs_errors() -> tuple[type[BaseException], ...]:
    """lazrs's own error (a LAZ write that fails inside the compressor: a full disk), if installed."""
    try:
        from lazrs import LazrsError
    except ImportError:
        return ()
    return (LazrsError,)


def _choose_format(path: Path, table: pa.Table, las_meta: dict, point_format: int | None,
                   version: str | None) -> tuple[str, int]:
    version = str(version or las_meta.get("version") or "1.4")
    if version not in _FORMATS_BY_VERSION:
        raise CloudFormatError(path, f"LAS version {version!r} not supported; use one of {sorted(_FORMATS_BY_VERSION)}")
    if point_format is None and las_meta.get("point_format") in _FORMATS_BY_VERSION[version]:
        point_format = las_meta["point_format"]
    if point_format is None:
        names = set(table.column_names)
        colour = {"red", "green", "blue"} & names
        if version == "1.4":
            point_format = 8 if "nir" in names else (7 if colour else 6)
        else:
            point_format = (2 if colour else 0) + (1 if "gps_time" in names else 0)
    if point_format not in _FORMATS_BY_VERSION[version]:
        raise CloudFormatError(path, f"point format {point_format} does not exist in LAS {version}")
    return version, int(point_format)


def _header(path: Path, table: pa.Table, meta: dict, fmt: int, version: str,
            source: str | None) -> laspy.LasHeader:
    header = laspy.LasHeader(point_format=fmt, version=version)
    las_meta = meta.get("las") or {}
    header.scales, header.offsets = _scales_offsets(path, table, las_meta)
    date = las_meta.get("creation_date")
    header.creation_date = dt.date.fromisoformat(date) if date else _FIXED_DATE
    header.generating_software = "pcss"  # not laspy's version string: same bytes across upgrades
    if las_meta.get("version") == version and las_meta.get("global_encoding") is not None:
        header.global_encoding.value = int(las_meta["global_encoding"])
    for record, data in sorted((las_meta.get("geotiff") or {}).items()):
        header.vlrs.append(laspy.VLR(user_id="LASF_Projection", record_id=int(record),
                                     description="GeoTIFF keys", record_data=base64.b64decode(data)))
    crs = meta.get("crs")
    if isinstance(crs, str) and re.match(r"\s*(PROJCS|GEOGCS|COMPD_CS|GEOCCS|PROJCRS|GEOGCRS|COMPOUNDCRS)\[", crs):
        header.vlrs.append(laspy.vlrs.known.WktCoordinateSystemVlr(crs))
        if version == "1.4":
            header.global_encoding.wkt = True
    header.vlrs.append(_pcss_vlr(meta, source))
    return header


def _pcss_vlr(meta: dict, source: str | None) -> laspy.VLR:
    kept = {k: v for k, v in meta.items() if k not in ("source", "points", "las", "crs")}
    payload = json.dumps({"classification": source, "metadata": kept}, sort_keys=True).encode()
    if len(payload) > _MAX_VLR_BYTES:  # a VLR holds at most 65535 bytes: keep the column name only
        payload = json.dumps({"classification": source}).encode()
    return laspy.VLR(user_id=_PCSS_VLR[0], record_id=_PCSS_VLR[1], description=_PCSS_DESCRIPTION,
                     record_data=payload)


# The coarsest step written: LAS stores a coordinate as a 32-bit integer times the scale, so an
# extent wider than 2^32 steps of 1 unit (4.3 million km in metres) holds no usable cloud.
_COARSEST_SCALE = 1.0


def _scales_offsets(path: Path, table: pa.Table, las_meta: dict) -> tuple[np.ndarray, np.ndarray]:
    xyz = [numpy_values(table.column(a)) for a in "xyz"]
    if las_meta.get("scales") and las_meta.get("offsets"):
        scales, offsets = np.asarray(las_meta["scales"], float), np.asarray(las_meta["offsets"], float)
        # The metadata's scales are the source file's, or any positive number in an edited file
        # (pcss.io.own_metadata checks no more). Used only where they hold this cloud: within
        # 32 bits (a too fine step does not), and no coarser than the coarsest step chosen below
        # (at 1e300 every coordinate is stored as 0). Otherwise the steps are chosen as for a
        # table without a source file: a refusal would stop a command over a number the file
        # needs none of, and the fallback is what a too fine scale already gets.
        if all(s <= _COARSEST_SCALE and _fits_int32(v, s, o) for v, s, o in zip(xyz, scales, offsets)):
            return scales, offsets
    # halves first: min + max of coordinates near the float64 limit would overflow to inf
    offsets = np.array([np.round(v.min() / 2 + v.max() / 2) if v.size else 0.0 for v in xyz])
    scales = np.full(3, 0.001)
    for i, (values, offset) in enumerate(zip(xyz, offsets)):
        while not _fits_int32(values, scales[i], offset):  # very wide extents: coarser steps
            if scales[i] >= _COARSEST_SCALE:
                raise CloudFormatError(path, f"{'xyz'[i]} spans {_span(values):.6g} units: LAS's 32-bit "
                                             f"coordinates cannot hold it in steps of {_COARSEST_SCALE} unit or finer")
            scales[i] *= 10
    return scales, offsets


def _span(values: np.ndarray) -> float:
    with np.errstate(over="ignore"):
        return float(values.max()) - float(values.min())


def _fits_int32(values: np.ndarray, scale: float, offset: float) -> bool:
    if not values.size:
        return True
    with np.errstate(over="ignore", invalid="ignore"):   # an overflow is a value that does not fit
        ints = np.round((values - offset) / scale)
    return ints.min() >= np.iinfo(np.int32).min and ints.max() <= np.iinfo(np.int32).max


def _standard_columns_used(table: pa.Table, fmt: laspy.PointFormat, source: str | None) -> set[str]:
    """The table columns that go into standard dimensions; the rest become extra bytes."""
    names = set(fmt.standard_dimension_names)
    used = {"x", "y", "z", "scan_angle"} | {n for n in _DIRECT if n in names}
    if source is not None:
        used.add(source)
    return used & set(table.column_names)


def _fill_standard(path: Path, table: pa.Table, record, header: laspy.LasHeader,
                   source: str | None) -> None:
    fmt = header.point_format
    names = set(fmt.standard_dimension_names)
    for axis, scale, offset in zip("XYZ", header.scales, header.offsets):
        values = numpy_values(table.column(axis.lower()))
        record[axis] = np.round((values - offset) / scale).astype(np.int32)
    if source is not None:
        record["classification"] = _fit(path, table, source, fmt, "classification")
    if "scan_angle" in table.column_names:
        degrees = numpy_values(table.column("scan_angle")).astype(np.float64)
        dim = "scan_angle" if "scan_angle" in names else "scan_angle_rank"
        raw = degrees / _SCAN_ANGLE_STEP if dim == "scan_angle" else degrees
        record[dim] = _fit(path, table, "scan_angle", fmt, dim, np.round(raw))
    for name in _DIRECT:
        if name in names and name in table.column_names:
            values = _las_intensity(table) if name == "intensity" else None
            record[name] = _fit(path, table, name, fmt, name, values)


def _las_intensity(table: pa.Table) -> np.ndarray:
    values = numpy_values(table.column("intensity")).astype(np.float64)
    if values.size and not np.array_equal(values, np.round(values)):
        if values.min() >= 0 and values.max() <= 1:  # normalised (e.g. RELLIS /65535)
            values = values * 65535
        values = np.clip(np.round(values), 0, 65535)
    return values


def _fit(path: Path, table: pa.Table, column: str, fmt: laspy.PointFormat, dim: str,
         values: np.ndarray | None = None) -> np.ndarray:
    """`values` (default: the column) checked against the LAS dimension's range, as its dtype."""
    values = numpy_values(table.column(column)) if values is None else values
    info = fmt.dimension_by_name(dim)
    if info.kind == laspy.DimensionKind.FloatingPoint:
        return values.astype(np.float64)
    signed = info.kind == laspy.DimensionKind.SignedInteger
    low, high = (-(2 ** (info.num_bits - 1)), 2 ** (info.num_bits - 1) - 1) if signed else (0, 2 ** info.num_bits - 1)
    if values.size and (not np.array_equal(values, np.round(values)) or values.min() < low or values.max() > high):
        raise CloudFormatError(
            path, f"column {column!r} does not fit LAS {dim} of point format {fmt.id} "
                  f"(integers {low}..{high}; values {values.min()}..{values.max()})")
    return values.astype(np.int64)


def _numpy_type(table: pa.Table, name: str) -> np.dtype:
    return np.dtype(table.schema.field(name).type.to_pandas_dtype())

