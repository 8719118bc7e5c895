"""The Chapter 3 grid of a run config (key ``range``): checks, settings, jobs.

The built-in ``range`` schema describes the section and fills its defaults; ``RangePlan`` then
checks what a schema cannot, each message naming the key:

- each experiment names a scans dataset of the run, splits the run converts (the test split is
  never the validation split), and a registry entry with the sensor's field of view (or a
  sensor grid, for ``pixel_grid: sensor``);
- every segment size of the grid is a feature spec (``m<segment>-d<search>``) listed for the
  dataset under ``features:``; every width has a batch size; the networks exist; the training
  settings build a ``pcss.train.TrainConfig``.

A ``networks`` entry is named after its architecture (``squeezesegv2: {crf: false}``) or is a
named variant of one (``squeezesegv2_crf: {network: squeezesegv2, crf: true}``): the name keys
its jobs and result paths, ``label`` its tables' column.

The grid is the thesis's one-factor design: a default setting (width, segment, bands) and, at
the other two factors' defaults, each value of a factor's sweep (Tables 3.1-3.2 vary the width,
3.3-3.4 the segment size, 3.5-3.6 the bands). ``RangePlan`` knows no paths and nothing of
Snakemake: it gives the image sets, the training cells and the evaluation cells, each with
only the parameters its own jobs depend on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from pcss.datasets.registry import load_dataset
from pcss.errors import ConfigError
from pcss.features.neighbourhoods import Neighbourhood
from pcss.range.bands import BAND_SETS, BANDS
from pcss.schema import fill_defaults, load_schema, validated
from pcss.train.config import TrainConfig

NETWORK_LABELS = {"unet": "U-Net", "segnet": "SegNet", "segunet3d": "SegUNet3D",
                  "squeezesegv2": "SqueezeSegV2", "pointseg": "PointSeg", "salsanext": "SalsaNext"}
BAND_LABELS = {"xyz": "without features", "features": "with features"}
FACTORS = ("width", "segment", "bands")


@dataclass(frozen=True)
class Setting:
    """One (width, segment size, band set) of a dataset's grid."""

    width: int
    segment: int
    bands: str                      # a BAND_SETS name, or band names joined by "-"

    @property
    def name(self) -> str:
        """The id in result paths: w1024-m50-features."""
        return f"w{self.width}-m{self.segment}-{self.bands}"

    @property
    def label(self) -> str:
        """How tables print it: 64×1024, 50 points, with features."""
        return f"{self.width} wide, {self.segment} points, {BAND_LABELS.get(self.bands, self.bands)}"

    def band_names(self) -> list[str]:
        return list(BAND_SETS[self.bands]) if self.bands in BAND_SETS else self.bands.split("-")


@dataclass(frozen=True)
class RangeExperiment:
    """One dataset's part of the grid, defaults applied."""

    dataset: str
    train: tuple[str, ...]
    val: str | None
    val_fraction: float
    val_gap: int
    test: str
    height: int
    pixel_grid: str
    search: float
    default: Setting
    settings: tuple[Setting, ...]   # the default first, then the sweeps' other values
    networks: tuple[str, ...]
    report: str | None              # the thesis layout its tables take (semanticposs | rellis3d)

    def spec(self, segment: int) -> str:
        """The feature spec of a segment size: m50-d0.5."""
        return str(Neighbourhood.min_count(segment, self.search))

    def projection(self, width: int) -> str:
        """The image set's id in paths: h64-w1024-angles."""
        return f"h{self.height}-w{width}-{self.pixel_grid}"

    def image_splits(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys([*self.train, *([self.val] if self.val else []), self.test]))

    def sweep_of(self, setting: Setting) -> tuple[str, ...]:
        """The factors whose sweep ``setting`` belongs to (all three for the default)."""
        return tuple(f for f in FACTORS
                     if all(getattr(setting, g) == getattr(self.default, g) for g in FACTORS if g != f))


class RangePlan:
    """The ``range`` section of a run config, checked against the rest of it."""

    def __init__(self, config: Mapping[str, Any], where: str = "config", *, check_builds: bool = True):
        """``check_builds``: build each network on the meta device to check its options (and
        import torch for it); a cluster job, whose config the main process checked, skips it."""
        self.check_builds = check_builds
        section = validated("range", config.get("range") or {"experiments": {}}, f"{where} (range)") \
            if config.get("range") else None
        self.where = where
        self.section: dict[str, Any] = section or {}
        self.experiments: dict[str, RangeExperiment] = {}
        if not section:
            return
        self.networks = self._networks(section["networks"])
        # the run's seed unless the section sets its own
        self.train_config = self._train_config({"seed": config.get("seed", 0), **section["training"]})
        self.batch_sizes = self._batch_sizes(section["batch_size"])
        for name, exp in section["experiments"].items():
            self.experiments[name] = self._experiment(name, exp, config)

    # ------------------------------------------------------------------ checks
    def _err(self, key: str, message: str) -> ConfigError:
        return ConfigError(f"{self.where}: range/{key}: {message}")

    def _networks(self, networks: Mapping[str, Any]) -> dict[str, dict]:
        entries = {name: dict(opts or {}) for name, opts in networks.items()}
        if self.check_builds:
            self._check_networks(entries)
        labels = [_label(name, opts) for name, opts in entries.items()]
        shared = sorted({label for label in labels if labels.count(label) > 1})
        if shared:
            raise self._err("networks", f"entries share the table label(s) {shared}: give each its own `label`")
        return entries

    def _check_networks(self, entries: Mapping[str, dict]) -> None:
        import torch   # lazily: the checks are the one part of the plan that needs it

        from pcss.range.networks import NETWORKS, build_network

        for name, opts in entries.items():
            network = opts.get("network", name)
            if network not in NETWORKS:
                raise self._err(f"networks/{name}", f"unknown network; known: {sorted(NETWORKS)}")
            if name in NETWORKS and network != name:
                raise self._err(f"networks/{name}/network", f"the entry {name} builds {name}; give a variant "
                                                            f"of {network} a name of its own")
            try:  # the architecture's own checks (base_channels...), on the meta device: no weights
                with torch.device("meta"):
                    build_network(network, 4, 2, **architecture(opts))
            except ValueError as exc:
                raise self._err(f"networks/{name}", str(exc)) from None

    def _train_config(self, training: Mapping[str, Any]) -> TrainConfig:
        if "batch_size" in training:
            raise self._err("training/batch_size", "set range/batch_size per width instead")
        try:
            return TrainConfig.from_dict(training)
        except ConfigError as exc:
            raise self._err("training", str(exc)) from None

    def _batch_sizes(self, sizes: Mapping[Any, Any]) -> dict[int, int]:
        out = {}
        for key, value in sizes.items():
            try:
                width = int(key)
            except (TypeError, ValueError):
                raise self._err(f"batch_size/{key}", "keys are image widths (512, 1024, 2048)") from None
            if width not in (512, 1024, 2048) or isinstance(value, bool) or not isinstance(value, int) \
                    or value < 1:
                raise self._err(f"batch_size/{key}", f"a positive integer per width 512, 1024 or 2048, got {value!r}")
            out[width] = value
        return out

    def _experiment(self, name: str, exp: Mapping[str, Any], config: Mapping[str, Any]) -> RangeExperiment:
        key = f"experiments/{name}"
        # per-dataset defaults (fill_defaults fills named properties only)
        exp = fill_defaults(load_schema("range")["properties"]["experiments"]["additionalProperties"], exp)
        if name not in config["datasets"]:
            raise self._err(key, f"{name!r} is not among the run's datasets")
        ds = load_dataset(name, config["dataset_dirs"])
        if ds.kind != "scans":
            raise self._err(key, f"{name!r} is a {ds.kind} dataset; range images need scans")
        splits = config["datasets"][name].get("splits") or list(ds.splits)
        for split in [*exp["train"], *([exp["val"]] if exp.get("val") else []), exp["test"]]:
            if split not in splits:
                raise self._err(key, f"split {split!r} is not converted by the run (splits: {splits})")
        if exp["test"] in exp["train"] or exp.get("val") == exp["test"]:
            raise self._err(key, f"the test split {exp['test']!r} may neither train nor validate")
        self._check_grid_source(key, ds, exp["pixel_grid"])
        default = self._setting(f"{key}/default", exp["default"])
        sweeps = exp.get("sweep") or {}
        settings = [default]
        for factor in FACTORS:
            for value in sweeps.get(factor, []):
                s = self._setting(f"{key}/sweep/{factor}", {**_as_dict(default), factor: value})
                if s not in settings:
                    settings.append(s)
        networks = tuple(exp.get("networks") or self.networks)
        for net in networks:
            if net not in self.networks:
                raise self._err(f"{key}/networks", f"{net!r} is not among range/networks {sorted(self.networks)}")
        experiment = RangeExperiment(
            dataset=name, train=tuple(exp["train"]), val=exp.get("val"), val_fraction=exp["val_fraction"],
            val_gap=exp["val_gap"], test=exp["test"], height=exp["height"], pixel_grid=exp["pixel_grid"],
            search=exp["search"], default=default, settings=tuple(settings), networks=networks,
            report=_report_layout(name, exp.get("report")))
        specs = set(config["features"].get(name, []))
        for s in settings:
            spec = experiment.spec(s.segment)
            if spec not in specs:
                raise self._err(key, f"segment size {s.segment} needs the feature spec {spec} listed under "
                                     f"features/{name} (has {sorted(specs)})")
            if s.width not in self.batch_sizes:
                raise self._err("batch_size", f"no batch size for width {s.width} (experiment {name})")
            for net in networks:
                if self.networks[net].get("crf") and s.band_names()[:3] != ["x", "y", "z"]:
                    raise self._err(f"networks/{net}/crf", f"the CRF reads x, y, z from the first three bands; "
                                                           f"setting {s.name} of {name} has {s.band_names()}")
        return experiment

    def _check_grid_source(self, key: str, ds, pixel_grid: str) -> None:
        if pixel_grid == "sensor" and not (ds.read or {}).get("grid"):
            raise self._err(f"{key}/pixel_grid", f"{ds.name!r} has no sensor grid (read.grid) in its "
                                                 "registry entry: use pixel_grid: angles")
        if pixel_grid == "angles" and not getattr(ds, "projection", None):
            raise self._err(key, f"{ds.name!r} has no projection (fov_up, fov_down) in its registry entry")

    def _setting(self, key: str, spec: Mapping[str, Any]) -> Setting:
        bands = spec["bands"]
        if not isinstance(bands, str):
            unknown = [b for b in bands if b not in BANDS]
            if unknown:
                raise self._err(key, f"unknown band(s) {unknown}; known: {list(BANDS)}")
            bands = "-".join(bands)
        return Setting(width=int(spec["width"]), segment=int(spec["segment"]), bands=bands)

    # ------------------------------------------------------------------ what the workflow reads
    def image_cells(self) -> list[tuple[str, str, str, str]]:
        """Every (dataset, split, feature spec, projection id) whose range images a job writes."""
        cells = []
        for exp in self.experiments.values():
            for s in exp.settings:
                for split in exp.image_splits():
                    cells.append((exp.dataset, split, exp.spec(s.segment), exp.projection(s.width)))
        return list(dict.fromkeys(cells))

    def train_cells(self) -> list[tuple[str, str, str]]:
        """Every (dataset, setting name, network) that is trained."""
        return [(exp.dataset, s.name, net) for exp in self.experiments.values()
                for s in exp.settings for net in exp.networks]

    def evaluate_cells(self) -> list[tuple[str, str, str, str]]:
        """Every (dataset, test split, setting name, network) that is scored."""
        return [(exp.dataset, exp.test, s.name, net) for exp in self.experiments.values()
                for s in exp.settings for net in exp.networks]

    def setting(self, dataset: str, name: str) -> Setting:
        for s in self.experiments[dataset].settings:
            if s.name == name:
                return s
        raise KeyError(f"{dataset}: no setting {name!r}")

    def train_params(self, dataset: str, setting: str, network: str) -> dict[str, Any]:
        """What one training job depends on (and nothing else, so a change reruns only it)."""
        exp, s = self.experiments[dataset], self.setting(dataset, setting)
        sec = self.section
        return {
            "network": self.architecture_of(network), "entry": network,
            "network_options": architecture(self.networks[network]),
            **self.loss_of(network),
            "bands": s.band_names(), "setting": s.name, "setting_label": s.label,
            "width": s.width, "segment": s.segment, "spec": exp.spec(s.segment),
            "projection": exp.projection(s.width),
            "training": {**self.train_config.to_dict(), "batch_size": self.batch_sizes[s.width]},
            "normalisation": sec["normalisation"],
            "augment": dict(sec["augment"]), "val_fraction": exp.val_fraction, "val_gap": exp.val_gap,
            "seed": self.train_config.seed,
        }

    def loss_of(self, network: str) -> dict[str, str]:
        """The loss and class weight formula a network trains with: its options', else its
        reference's (the network class's), else the section's formula."""
        from pcss.range.networks import NETWORKS   # the range jobs' own import (torch)

        opts, cls = self.networks[network], NETWORKS[self.architecture_of(network)]
        return {"loss": opts.get("loss", cls.loss),
                "class_weights": opts.get("class_weights") or cls.class_weights or self.section["class_weights"]}

    def evaluate_params(self, dataset: str, setting: str, network: str) -> dict[str, Any]:
        s = self.setting(dataset, setting)
        return {"network": network, "network_label": _label(network, self.networks[network]),
                "setting": s.name, "setting_label": s.label, "postprocess": dict(self.section["postprocess"]),
                "figure_frames": self.section["figure_frames"]}

    def architecture_of(self, network: str) -> str:
        """The architecture a ``networks`` entry builds (a variant's ``network``, else its name)."""
        return self.networks[network].get("network", network)

    def report_cells(self) -> list[tuple[str, str]]:
        """(dataset, thesis layout) of every experiment that fills thesis tables."""
        return [(e.dataset, e.report) for e in self.experiments.values() if e.report]


TRAINING_OPTIONS = ("loss", "class_weights")
ENTRY_OPTIONS = ("network", "label")   # which architecture and how tables name it: not built


def architecture(options: Mapping[str, Any]) -> dict[str, Any]:
    """A network's options that build it (build_network's keywords), without how it trains."""
    return {k: v for k, v in options.items() if k not in TRAINING_OPTIONS + ENTRY_OPTIONS}


def _label(name: str, options: Mapping[str, Any]) -> str:
    """How tables name a ``networks`` entry: its ``label``, else its architecture's (a variant's
    name in brackets, so that two entries of one architecture stay apart)."""
    network = options.get("network", name)
    default = NETWORK_LABELS.get(network, network)
    return options.get("label") or (default if network == name else f"{default} ({name})")


def _as_dict(s: Setting) -> dict[str, Any]:
    return {"width": s.width, "segment": s.segment, "bands": s.bands}


def _report_layout(dataset: str, report: str | None) -> str | None:
    if report == "none":
        return None
    if report:
        return report
    return dataset if dataset in ("semanticposs", "rellis3d") else "semanticposs"

