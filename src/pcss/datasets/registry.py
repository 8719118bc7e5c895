"""The dataset registry: one YAML file per dataset, validated on load.

Entries are looked up by name in a search path: the folders a run config lists under
``dataset_dirs`` (a user's own datasets), then the built-in entries shipped in the package
(``pcss/data/datasets``). The first file ``<name>.yaml`` found wins, so a user's entry can
also replace a built-in one.

A `Dataset` says where a dataset's raw files are, how to read them (``pcss.io`` format and
options), how to turn native coordinates into metres, which class map turns the dataset's own
label ids into an experiment's classes, and which files (and regions of them) form each split.
For spinning-LiDAR frames (kind ``scans``) it may also give the sensor's vertical field of view,
``projection`` = {"fov_up": deg, "fov_down": deg}, which the range-image stage projects with.
"""

from __future__ import annotations

import copy
import functools
import glob
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping


from pcss.errors import ConfigError
from pcss.schema import builtin, load_schema, load_yaml, validate_against

BUILTIN_DATASETS = builtin("datasets")

# Defaults for the environment variables dataset locations use, relative to the working
# directory (the workflow's: the checkout): the real samples' folder and the datasets' root.
ENV_DEFAULTS = {"PCSS_SHARED_DATA": "resources/samples",
                "PCSS_DATASETS_ROOT": "resources/datasets"}

SearchPath = str | Path | Iterable[str | Path] | None

# A registry name: the dataset schema's identifier ($defs/identifier), which every entry's name is.
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")

_VAR = re.compile(r"\$\{(\w+)(?::-([^}]*))?\}")


def expand(text: str, env: Mapping[str, str] | None = None) -> str:
    """Expand ``${VAR}`` and ``${VAR:-default}``; unset variables without default use ENV_DEFAULTS."""
    env = os.environ if env is None else env

    def sub(match: re.Match) -> str:
        name, default = match.group(1), match.group(2)
        value = env.get(name) or default or ENV_DEFAULTS.get(name)
        if value is None:
            raise ConfigError(f"environment variable {name} is not set (needed by {text!r})")
        return value

    return _VAR.sub(sub, text)


@dataclass(frozen=True)
class ClassMap:
    """Native label id → experiment class index; unlisted ids go to `ignore`."""

    name: str
    names: tuple[str, ...]
    mapping: dict[int, int]
    ignore: int = -1

    def lookup(self) -> tuple[Any, int]:
        """A dense lookup array for native ids 0..max, and its offset (for negative ids)."""
        import numpy as np

        keys = list(self.mapping)
        low = min(min(keys, default=0), 0)
        table = np.full(max(keys, default=0) - low + 1, self.ignore, dtype=np.int32)
        for native, cls in self.mapping.items():
            table[native - low] = cls
        return table, low


@dataclass(frozen=True)
class SplitPart:
    files: tuple[str, ...]
    region: dict[str, float] | None = None
    list_file: str | None = None


@dataclass(frozen=True)
class Dataset:
    name: str
    kind: str
    format: str
    location: str
    read: dict[str, Any]
    unit: str
    to_metres: float
    offset: tuple[float, float, float]
    crs: str
    tiling: dict[str, Any]
    classes: dict[int, str]
    class_maps: dict[str, ClassMap]
    default_class_map: str
    splits: dict[str, tuple[SplitPart, ...]]
    raw: dict[str, Any] = field(repr=False, default_factory=dict)
    # kind scans: the vertical field of view in degrees, {"fov_up": ..., "fov_down": ...}; None
    # where the entry gives none.
    projection: dict[str, float] | None = None

    @property
    def root(self) -> Path:
        return Path(expand(self.location))

    def class_map(self, name: str | None = None) -> ClassMap:
        name = name or self.default_class_map
        if name not in self.class_maps:
            raise ConfigError(f"dataset {self.name}: no class map {name!r}; known: {sorted(self.class_maps)}")
        return self.class_maps[name]

    def split_files(self, split: str, must_exist: bool = True) -> list[Path]:
        """The raw files of one split, sorted; an error names the dataset and pattern if none match."""
        files: list[Path] = []
        for part in self.parts(split):
            files.extend(self.part_files(part, must_exist))
        return files

    def part_files(self, part: SplitPart, must_exist: bool = True) -> list[Path]:
        """A part's files: its glob patterns, then the scans its list file names (RELLIS-3D's
        ``pt_*.lst``: one ``<scan> <label>`` pair per line, relative to the dataset root)."""
        found: list[Path] = []
        for pattern in part.files:
            full = self.root / pattern
            matches = sorted(Path(p) for p in glob.glob(str(full), recursive=True))
            if not matches and not glob.has_magic(pattern) and not must_exist:
                matches = [full]
            if not matches and must_exist:
                raise ConfigError(f"dataset {self.name}: no raw file matches {full} "
                                  f"(set the location in its registry entry, {self.name}.yaml, or its environment variable)")
            found.extend(matches)
        if part.list_file:
            found.extend(self._listed(self.root / part.list_file, must_exist))
        return found

    def _listed(self, list_file: Path, must_exist: bool) -> list[Path]:
        if not list_file.is_file():
            if must_exist:
                raise ConfigError(f"dataset {self.name}: split list {list_file} does not exist")
            return [list_file]
        lines = [line.split() for line in list_file.read_text().splitlines() if line.strip()]
        for number, fields in enumerate(lines, 1):
            check_inside(fields[0], f"{list_file}: line {number}")
        return [self.root / fields[0] for fields in lines]

    def parts(self, split: str) -> tuple[SplitPart, ...]:
        if split not in self.splits:
            raise ConfigError(f"dataset {self.name}: no split {split!r}; known: {sorted(self.splits)}")
        return self.splits[split]


def search_path(dirs: SearchPath = None) -> list[Path]:
    """The folders searched for entries: ``dirs`` (one folder or several) then the built-ins."""
    if dirs is None:
        dirs = []
    elif isinstance(dirs, (str, Path)):
        dirs = [dirs]
    return [*(Path(d) for d in dirs), BUILTIN_DATASETS]


def check_name(name: str, where: str = "dataset name") -> None:
    """ConfigError unless ``name`` is a registry name (the schema's identifier, as every entry's
    ``name`` is): one like ``../../x`` would find a ``<name>.yaml`` outside the registry folders."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigError(f"{where}: {name!r} is not a dataset name (lower-case letters, digits and _, "
                          "starting with a letter: an entry <name>.yaml of the registry)")


def entry_path(name: str, dirs: SearchPath = None) -> Path:
    """The file of dataset ``name``: the first ``<name>.yaml`` along the search path."""
    check_name(name)
    folders = search_path(dirs)
    for folder in folders:
        path = folder / f"{name}.yaml"
        if path.is_file():
            return path
    raise ConfigError(f"unknown dataset {name!r}: no {name}.yaml in {[str(f) for f in folders]} "
                      f"(known: {available(dirs)})")


def load_dataset(name_or_path: str | Path, dirs: SearchPath = None) -> Dataset:
    """Load and validate one dataset description, by name (along ``search_path(dirs)``) or by
    the path of its YAML file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ConfigError(f"unknown dataset {name_or_path!r}: {path} does not exist")
    else:
        path = entry_path(str(name_or_path), dirs)
    stat = path.stat()
    doc = copy.deepcopy(_validated_entry(path, stat.st_mtime_ns, stat.st_size))
    return _build(doc, path)


# One parse and validation per entry file and version: the workflow's plans ask for the same
# entries some 30 times while the Snakefile loads, and every cluster job loads it again.
@functools.lru_cache(maxsize=256)
def _validated_entry(path: Path, mtime_ns: int, size: int) -> dict:
    with open(path) as fh:
        doc = load_yaml(fh)
    validate_against(load_schema("dataset"), doc, str(path))
    if doc["name"] != path.stem:
        raise ConfigError(f"{path}: name {doc['name']!r} differs from the file name")
    return doc


def check_inside(relative: str, where: str) -> None:
    """ConfigError unless a path relative to a dataset's location stays under it: not absolute,
    no ``..`` out of it (decided on the text, before anything is read or written there)."""
    if os.path.isabs(relative) or os.path.normpath(relative).split(os.sep)[0] == os.pardir:
        raise ConfigError(f"{where}: {relative!r} leaves the dataset's location (give a path under it)")


def _location_paths(doc: dict) -> Iterator[tuple[str, str]]:
    """(key, path) of every path an entry gives relative to its location."""
    for i, item in enumerate((doc.get("sample") or {}).get("files") or []):
        yield f"sample/files/{i}/path", item["path"]
    for split, parts in (doc.get("splits") or {}).items():
        for i, part in enumerate(parts):
            for j, pattern in enumerate(part.get("files") or ()):
                yield f"splits/{split}/{i}/files/{j}", pattern
            if part.get("list_file"):
                yield f"splits/{split}/{i}/list_file", part["list_file"]
    for i, item in enumerate((doc.get("source") or {}).get("archives") or []):
        if item.get("extract_to"):
            yield f"source/archives/{i}/extract_to", item["extract_to"]


def _build(doc: dict, path: Path) -> Dataset:
    for key, relative in _location_paths(doc):
        check_inside(relative, f"{path}: {key}")
    classes = {int(k): str(v) for k, v in (doc.get("classes") or {}).items()}
    maps = {}
    for map_name, spec in (doc.get("class_maps") or {}).items():
        mapping = {int(k): int(v) for k, v in (spec.get("map") or {}).items()}
        unknown = sorted(set(mapping) - set(classes))
        if classes and unknown:
            raise ConfigError(f"{path}: class map {map_name} maps ids {unknown} that are not in classes")
        maps[map_name] = ClassMap(map_name, tuple(spec["names"]), mapping, int(spec.get("ignore", -1)))
    splits = {
        split: tuple(SplitPart(tuple(p.get("files") or ()), p.get("region"), p.get("list_file")) for p in parts)
        for split, parts in (doc.get("splits") or {}).items()
    }
    default_map = doc.get("default_class_map")
    if default_map is not None and default_map not in maps:
        raise ConfigError(f"{path}: default_class_map {default_map!r} is not among {sorted(maps)}")
    offset = tuple(float(v) for v in (doc.get("offset") or (0, 0, 0)))
    projection = _projection(doc.get("projection"), path)
    return Dataset(
        name=doc["name"], kind=doc["kind"], format=doc["format"], location=str(doc["location"]),
        read=dict(doc.get("read") or {}), unit=doc.get("unit", "unknown"),
        to_metres=float(doc.get("to_metres", 1.0)), offset=offset, crs=str(doc.get("crs", "unknown")),
        tiling=dict(doc.get("tiling") or {"mode": "grid", "size": 50, "buffer": 3}),
        classes=classes, class_maps=maps, default_class_map=default_map, splits=splits, raw=doc,
        projection=projection,
    )


def _projection(spec: dict | None, path: Path) -> dict[str, float] | None:
    """The entry's field of view, checked: fov_down below fov_up (the schema cannot compare)."""
    if spec is None:
        return None
    up, down = float(spec["fov_up"]), float(spec["fov_down"])
    if not down < up:
        raise ConfigError(f"{path}: projection fov_down ({down:g}) must be below fov_up ({up:g})")
    return {"fov_up": up, "fov_down": down}


def available(dirs: SearchPath = None) -> list[str]:
    """Every dataset name along the search path."""
    return sorted({p.stem for folder in search_path(dirs) for p in folder.glob("*.yaml")})
