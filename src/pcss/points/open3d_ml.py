"""Open3D-ML's RandLA-Net configs as pcss point-network settings (``pcss import-model``'s half
that reads no weights: pcss.points.open3d_ml_import writes the model).

A config (one of the YAML files Open3D-ML 0.20 ships, ``ml3d/configs/randlanet_*.yml``, by name,
or any such file by path) says how its model was fed: ``model`` holds the network (layers,
widths, neighbours, sampling ratios, classes), the points per patch, the grid cell and the
``augment`` whose ``recenter`` and ``normalize`` Open3D-ML applies at test time too (the rest:
training only); ``dataset.name`` names the dataset class whose ``get_data`` made the points
(its frame: Toronto-3D's UTM coordinates minus ``UTM_OFFSET``) and the features (``feat``: RGB,
or none), and whose labels the class indices are (``get_label_to_names`` less
``model.ignored_label_inds``, in order, as Open3D-ML's ``filter_valid_label`` maps them).

``DATASET_CLASSES`` holds what pcss knows of each dataset class of Open3D-ML 0.20 (checked
against the installed classes by tests/points/test_open3d_ml.py); ``describe`` turns a config
into the sidecar keys of a pcss RandLA-Net model, or refuses it with a ConfigError naming the
config and the key pcss cannot represent:

- ``model.name`` other than RandLANet, ``dataset.name`` of a class pcss does not know;
- ``model.augment.recenter`` without x and y (``randlanet_pandaset`` has no ``augment``): the
  network would see absolute horizontal coordinates of the source dataset's frame, which a
  user's cloud is not in (and ``pcss predict`` re-anchors clouds far from a model's origin);
- a ``normalize`` method other than ``linear``, or a feature ``scale`` that is not positive;
- ``model.in_channels`` other than 3 (x, y, z alone) or 3 + the dataset class's features, or
  with features pcss cannot give on the source's scale (SemanticKITTI's remission);
- layer counts that disagree (``num_layers``, ``sub_sampling_ratio``, ``dim_output``), and
  class indices beyond the dataset class's labels.

Only the standard library and pcss's config and file helpers are imported here.
"""

from __future__ import annotations

import importlib.util
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from pcss.datasets.download import sha256_file
from pcss.errors import ConfigError
from pcss.schema import read_yaml

SOURCE = "Open3D-ML"
# The RandLA-Net configs Open3D-ML 0.20 ships (ml3d/configs), by the name `--config` takes.
RANDLANET_CONFIGS = ("randlanet_toronto3d", "randlanet_semantic3d", "randlanet_s3dis",
                     "randlanet_parislille3d", "randlanet_semantickitti", "randlanet_pandaset")
# Open3D-ML's RandLANet.__init__ defaults: a config that leaves a key out gets these.
MODEL_DEFAULTS = {"name": "RandLANet", "num_neighbors": 16, "num_layers": 4, "num_points": 4096 * 11,
                  "num_classes": 19, "ignored_label_inds": [0], "sub_sampling_ratio": [4, 4, 4, 4],
                  "in_channels": 3, "dim_features": 8, "dim_output": [16, 64, 128, 256], "grid_size": 0.06,
                  "augment": {}}
# Open3D-ML's test pass: probabilities smoothed 0.95 (RandLANet.update_probs) until every
# point's possibility passes 0.5 (SemanticSegmentation.update_tests), spatially regular patches.
SMOOTHING, THRESHOLD = 0.95, 0.5
TEST_AUGMENT = ("recenter", "normalize")      # the augmentations Open3D-ML applies at test time


@dataclass(frozen=True)
class DatasetClass:
    """What an Open3D-ML dataset class's ``get_data`` gives a network, and its labels."""

    labels: Mapping[int, str]                 # get_label_to_names()
    frame: str                                # the coordinates get_data gives
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)   # subtracted from the file's by get_data
    feat: tuple[str, ...] = ()                # pcss cloud columns of get_data's 'feat', in order
    feat_inputs: str = ""                     # what they are, on which scale
    not_representable: str = ""               # why pcss cannot give 'feat' on the source's scale


def _names(*names: str, start: int = 0) -> dict[int, str]:
    return dict(enumerate(names, start))


DATASET_CLASSES: dict[str, DatasetClass] = {
    "Toronto3D": DatasetClass(
        _names("Unclassified", "Ground", "Road_markings", "Natural", "Building", "Utility_line", "Pole", "Car",
               "Fence"),
        "Toronto-3D's UTM coordinates (zone 17N, metres) minus the class's UTM_OFFSET (627285, 4841948, 0)",
        (627285.0, 4841948.0, 0.0), ("red", "green", "blue"),
        "RGB as the PLY files store it, 8-bit (0-255)"),
    "Semantic3D": DatasetClass(
        _names("unlabeled", "man-made terrain", "natural terrain", "high vegetation", "low vegetation",
               "buildings", "hard scape", "scanning artefacts", "cars"),
        "each scan's own coordinates as its .txt stores them (metres, z up)", feat=("red", "green", "blue"),
        feat_inputs="RGB of the .txt columns 5-7, 8-bit (0-255); the intensity column is read, not fed"),
    "S3DIS": DatasetClass(
        _names("ceiling", "floor", "wall", "beam", "column", "window", "door", "table", "chair", "sofa",
               "bookcase", "board", "clutter"),
        "S3DIS's annotation coordinates as stored (each area's frame, metres, z up)",
        feat=("red", "green", "blue"), feat_inputs="RGB as the annotation files store it, 8-bit (0-255)"),
    "ParisLille3D": DatasetClass(
        _names("unclassified", "ground", "building", "pole-road_sign-traffic_light", "bollard-small_pole",
               "trash_can", "barrier", "pedestrian", "car", "natural-vegetation"),
        "the PLY files' coordinates as stored (metres), in float32"),
    "SemanticKITTI": DatasetClass(
        _names("unlabeled", "car", "bicycle", "motorcycle", "truck", "other-vehicle", "person", "bicyclist",
               "motorcyclist", "road", "parking", "sidewalk", "other-ground", "building", "fence", "vegetation",
               "trunk", "terrain", "pole", "traffic-sign"),
        "one scan in the sensor's frame (origin at the Velodyne, x forward, z up: the road near z = -1.73 m)",
        feat=("intensity",), feat_inputs="the scan's remission (0-1)",
        not_representable="SemanticKITTI's remission (0-1 from the Velodyne HDL-64E) has no fixed relation to "
                          "a LAS intensity"),
    "Pandaset": DatasetClass(
        _names("Reflection", "Vegetation", "Ground", "Road", "Lane Line Marking", "Stop Line Marking",
               "Other Road Marking", "Sidewalk", "Driveway", "Car", "Pickup Truck", "Medium-sized Truck",
               "Semi-truck", "Towed Object", "Motorcycle", "Other Vehicle - Construction Vehicle",
               "Other Vehicle - Uncommon", "Other Vehicle - Pedicab", "Emergency Vehicle", "Bus",
               "Personal Mobility Device", "Motorized Scooter", "Bicycle", "Train", "Trolley", "Tram / Subway",
               "Pedestrian", "Pedestrian with Object", "Animals - Bird", "Animals - Other", "Pylons",
               "Road Barriers", "Signs", "Cones", "Construction Signs", "Temporary Construction Barriers",
               "Rolling Containers", "Building", "Other Static Object", start=1),
        "Pandaset's world frame of each sequence (metres)"),
}


@dataclass(frozen=True)
class ConfigFile:
    """An Open3D-ML config as read: the document, its file, its name for the sidecar (a shipped
    config's name, else the path given), the SHA-256 of the file, the Open3D-ML version whose
    copy was read (a shipped config's; None for a path)."""

    doc: dict[str, Any]
    path: Path
    label: str
    sha256: str
    version: str | None


def config_file(config: str) -> tuple[Path, bool]:
    """(the YAML file, whether it is a shipped config) of ``--config``: a shipped config's name
    (looked up in the installed Open3D-ML, open3d-cpu's ``ml3d/configs``, without importing it)
    or a path."""
    path = Path(config)
    if path.suffix in (".yml", ".yaml") or len(path.parts) > 1 or path.exists():
        if not path.is_file():
            raise ConfigError(f"--config {config}: no such file")
        return path, False
    if config not in RANDLANET_CONFIGS:
        raise ConfigError(f"--config {config!r}: not an Open3D-ML 0.20 RandLA-Net config; known: "
                          f"{', '.join(RANDLANET_CONFIGS)} (or the path of a YAML file)")
    spec = importlib.util.find_spec("open3d")
    for root in list(spec.submodule_search_locations or []) if spec else []:
        for sub in ("_ml3d", "ml3d"):
            found = Path(root) / sub / "configs" / f"{config}.yml"
            if found.is_file():
                return found, True
    raise ConfigError(f"--config {config}: Open3D-ML's configs are not installed here (the open3d-cpu "
                      "package); give the path of the YAML file")


def open3d_version() -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    for name in ("open3d-cpu", "open3d"):
        try:
            return version(name)
        except PackageNotFoundError:
            continue
    return None


def read_config(config: str) -> ConfigFile:
    """``--config`` read (``config_file``); ConfigError naming the file unless it is YAML with a
    ``model`` section."""
    path, shipped = config_file(config)
    doc = read_yaml(path, "Open3D-ML config")
    if not isinstance(doc, dict) or not isinstance(doc.get("model"), dict):
        raise ConfigError(f"{path}: not an Open3D-ML config (no `model` section)")
    return ConfigFile(doc, path, config if shipped else str(path), sha256_file(path),
                      open3d_version() if shipped else None)


def describe(config: Mapping[str, Any], where: str) -> dict[str, Any]:
    """The sidecar keys of a pcss RandLA-Net (``architecture`` and ``imported`` included, with
    notes for the user in ``imported/notes``) of an Open3D-ML config (the module docstring);
    ``where`` names the config in errors."""
    model = {**MODEL_DEFAULTS, **{k: v for k, v in config["model"].items() if v is not None}}
    dataset = config.get("dataset") if isinstance(config.get("dataset"), dict) else {}

    def refuse(key: str, why: str):     # clipped: a value of a crafted config can be megabytes long
        raise ConfigError(f"{where}: {key}: {why if len(why) <= 500 else why[:500] + '...'}; pcss cannot "
                          "represent this config")

    if model["name"] != "RandLANet":
        refuse("model.name", f"{model['name']!r} is not RandLANet")
    name = dataset.get("name")
    if name not in DATASET_CLASSES:
        refuse("dataset.name", f"{name!r}: pcss does not know which points and features that dataset class "
                               f"gives (known: {', '.join(DATASET_CLASSES)})")
    source = DATASET_CLASSES[name]
    layers = _integer(model, "num_layers", where)
    for key in ("sub_sampling_ratio", "dim_output"):
        if not isinstance(model[key], list) or len(model[key]) != layers:
            refuse(f"model.{key}", f"{model[key]!r} is not one value per layer (num_layers {layers})")
    notes: list[str] = []
    columns = _columns(model, source, name, refuse, notes)
    recenter, normalize, scaling, training_only = _augment(model["augment"], columns, name, refuse)
    label_ids, ignored = _labels(model, source, name, refuse)
    architecture = {"network": "randlanet", "in_channels": 3 + len(columns), "n_classes": len(label_ids),
                    "dims": [_integer({"v": d}, "v", where, f"model.dim_output {model['dim_output']}")
                             for d in model["dim_output"]],
                    "feature_dim": _integer(model, "dim_features", where)}
    sampling = {"num_points": _integer(model, "num_points", where), "k": _integer(model, "num_neighbors", where),
                "ratios": [_integer({"v": r}, "v", where, f"model.sub_sampling_ratio {model['sub_sampling_ratio']}")
                           for r in model["sub_sampling_ratio"]],
                "grid": _number(model, "grid_size", where), "noise": None, "threshold": THRESHOLD,
                "smoothing": SMOOTHING, "recenter": recenter, "normalize": normalize, "inference_batch": 4}
    frame = (f"{source.frame}; each patch minus its mean in {_axes(recenter)}"
             + (" and divided by its bounding box's largest side" if normalize == "linear" else ", in metres"))
    if 2 not in recenter and normalize != "linear":
        frame += ": z reaches the network as this frame gives it"
    inputs = "x, y, z" + (f", then {', '.join(columns)} ({source.feat_inputs})" if columns else " alone")
    if columns:
        unscaled = scaling == ([0.0] * len(columns), [1.0] * len(columns))
        inputs += ", fed as stored" if unscaled else f", minus {scaling[0][0]:g} and divided by {scaling[1][0]:g}"
    sidecar = {
        "kind": "point network", "dataset": name, "subset": "open3d-ml", "subset_label": f"{SOURCE} {where}",
        "columns": columns, "neighbourhood": None, "sampling": sampling,
        "feature_scaling": {"columns": columns, "mean": scaling[0], "std": scaling[1]},
        "class_names": [source.labels[i] for i in label_ids], "ignore_index": -1,
        "offset": list(source.offset), "architecture": architecture,
        "imported": {"source": SOURCE, "dataset_class": name, "label_ids": label_ids,
                     "ignored_labels": [{"id": i, "name": source.labels.get(i)} for i in ignored],
                     "frame": frame, "inputs": inputs, "training_augment": training_only, "notes": notes},
    }
    return sidecar


def _columns(model, source: DatasetClass, name: str, refuse, notes: list[str]) -> list[str]:
    """The cloud columns fed after x, y, z: the dataset class's features, or none."""
    channels = model["in_channels"]
    if channels == 3 + len(source.feat) and source.feat:
        if source.not_representable:
            refuse("model.in_channels", f"{channels} feeds {', '.join(source.feat)}: {source.not_representable}")
        return list(source.feat)
    if channels == 3:
        if source.feat:
            notes.append(f"model.in_channels 3: the network takes x, y, z alone, which pcss feeds; Open3D-ML "
                         f"0.20's {name} class also gives {source.feat_inputs} as a feature, which its own "
                         "pipeline then refuses with this config ('Wrong feature dimension')")
        return []
    expected = "3 (x, y, z)" + (f" or {3 + len(source.feat)} (x, y, z, {', '.join(source.feat)})"
                                if source.feat else "")
    refuse("model.in_channels", f"{channels!r}: the {name} class feeds {expected}")


def _augment(augment, columns: list[str], name: str, refuse):
    """(recenter axes, normalize, (feature means, deviations), training-only augmentations)."""
    augment = _mapping(augment, "model.augment", refuse)
    recenter_cfg = _mapping(augment.get("recenter"), "model.augment.recenter", refuse)
    axes: list[int] = []
    if recenter_cfg:        # Open3D-ML: an empty or null recenter recentres nothing
        dims = recenter_cfg.get("dim", [0, 1, 2])
        if not (isinstance(dims, list) and all(d in (0, 1, 2) and not isinstance(d, bool) for d in dims)
                and len(set(dims)) == len(dims)):
            refuse("model.augment.recenter.dim", f"{dims!r} is not a list of distinct axes 0, 1, 2")
        axes = sorted(int(d) for d in dims)
    if not {0, 1} <= set(axes):
        refuse("model.augment.recenter", f"{'absent' if not axes else 'only ' + _axes(axes)}: the network takes "
                                         f"absolute x, y of {name}'s frame, which a user's cloud is not in (pcss "
                                         "recentres each patch in x and y at least)")
    normalize_cfg = _mapping(augment.get("normalize"), "model.augment.normalize", refuse)
    normalize = "none"
    if "points" in normalize_cfg:
        method = _mapping(normalize_cfg["points"], "model.augment.normalize.points", refuse).get("method", "linear")
        if method != "linear":
            refuse("model.augment.normalize.points.method", f"{method!r}: pcss scales patches linearly only")
        normalize = "linear"
    mean, std = [0.0] * len(columns), [1.0] * len(columns)
    if "feat" in normalize_cfg and columns:     # Open3D-ML skips it where there are no features
        feat = _mapping(normalize_cfg["feat"], "model.augment.normalize.feat", refuse)
        if feat.get("method", "linear") != "linear":
            refuse("model.augment.normalize.feat.method", f"{feat.get('method')!r}: pcss scales features linearly")
        bias, scale = feat.get("bias", 0), feat.get("scale", 1)
        if not all(_finite(v) for v in (bias, scale)) or scale <= 0:
            refuse("model.augment.normalize.feat", f"bias {bias!r}, scale {scale!r}: finite numbers, scale > 0, "
                                                   "expected")
        mean, std = [float(bias)] * len(columns), [float(scale)] * len(columns)
    training_only = sorted(str(k) for k in augment if k not in TEST_AUGMENT)
    return axes, normalize, (mean, std), training_only


def _labels(model, source: DatasetClass, name: str, refuse) -> tuple[list[int], list[int]]:
    """(the dataset label of each class index, the ignored labels): the labels less those in
    ``ignored_label_inds``, in order (Open3D-ML's filter_valid_label)."""
    ignored = model["ignored_label_inds"]
    if not isinstance(ignored, list) or not all(isinstance(i, int) and not isinstance(i, bool) for i in ignored):
        refuse("model.ignored_label_inds", f"{ignored!r} is not a list of labels")
    classes = model["num_classes"]
    if not isinstance(classes, int) or isinstance(classes, bool) or not 1 <= classes <= len(source.labels):
        refuse("model.num_classes", f"{classes!r} is not a number of classes from 1 to the {len(source.labels)} "
                                    f"labels of the {name} class")
    skipped = sorted({i for i in ignored if i >= 0})
    ids = [i for i in range(classes + len(skipped)) if i not in skipped][:classes]
    unnamed = [i for i in ids if i not in source.labels]
    if unnamed:
        refuse("model.num_classes", f"{classes} classes (less the ignored {skipped}) reach labels {unnamed}, "
                                    f"which the {name} class does not name")
    return ids, sorted(set(ignored))


def _mapping(value: Any, key: str, refuse) -> dict:
    """``value`` as a mapping ({} for none); refused naming ``key`` otherwise."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        refuse(key, f"{value!r} is not a mapping")
    return value


def _integer(section: Mapping[str, Any], key: str, where: str, name: str | None = None) -> int:
    value = section[key]
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ConfigError(f"{where}: {name or 'model.' + key}: {value!r} is not a positive integer")
    return value


def _number(section: Mapping[str, Any], key: str, where: str) -> float:
    value = section[key]
    if not _finite(value) or value <= 0:
        raise ConfigError(f"{where}: model.{key}: {value!r} is not a positive number")
    return float(value)


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _axes(axes: list[int]) -> str:
    return ", ".join("xyz"[a] for a in axes)
