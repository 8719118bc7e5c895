"""The Chapter 2 grid of a run config (key ``classic``): checks, experiments, jobs.

The built-in ``classic`` schema describes the section and fills its defaults; ``ClassicPlan``
then checks what a schema cannot (every message names the key):

- each experiment names a dataset of the run, splits that the run converts, a feature spec
  listed for that dataset under ``features:``, and supports that are scales of that spec;
- every classifier's parameters build (unknown names and bad values are errors now, not
  inside a job), the per-experiment classifier lists are among ``classifiers``;
- the feature names resolve and are computed by the run (``feature_names``).

``ClassicPlan(config)`` is what the workflow reads: the experiments with their defaults, the
(dataset, support, classifier) training cells, the evaluation and importance cells, each
dataset's validation that chooses the setting its tables show (``choices``,
``pcss.classic.choice``), and one classifier's parameters (and only its own, so that changing
them touches only its jobs). It knows no paths and nothing of Snakemake. The section's
``report`` settings are the report's (``pcss.report.chapter2``), kept here as given.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass
from typing import Any, Mapping

from pcss.classic.choice import SETTING_LABELS, Choice, plan_choice
from pcss.classic.classifiers import ORDER, build_classifier, canonical_name
from pcss.classic.codes import las_codes
from pcss.classic.data import CHAPTER2_FEATURES, THESIS_TRAIN_SAMPLE, chapter2_columns, scale_name
from pcss.classic.normalise import DEFAULT as DEFAULT_NORMALISATION
from pcss.classic.sizing import job_threads
from pcss.datasets.registry import load_dataset
from pcss.errors import ConfigError
from pcss.features import registry
from pcss.features.ground import GroundSettings
from pcss.features.neighbourhoods import Neighbourhood
from pcss.schema import validated

HEIGHTS = {"absolute": "height", "above_ground": "height_above_ground"}
SEPARATOR = "+"   # experiment id of a variant: <dataset>+<variant>


def experiment_name(dataset: str, setting: str | None = None) -> str:
    """The id in result paths: the dataset, or <dataset>+<variant>."""
    return dataset if setting is None else f"{dataset}{SEPARATOR}{setting}"


@dataclass(frozen=True)
class Experiment:
    """One dataset's part of the grid, defaults applied; a variant is one more Experiment of
    the same dataset with its ``setting`` named."""

    dataset: str
    train: str
    tests: tuple[str, ...]
    neighbourhood: str
    supports: tuple[str, ...]       # scale names: r0.5, r1, ...
    sample: int | None
    seed: int
    classifiers: tuple[str, ...]
    normalisation: str = DEFAULT_NORMALISATION
    height: str = "absolute"
    ground: Mapping[str, float] | None = None
    setting: str | None = None      # the variant's name; None for the experiment's default
    setting_label: str | None = None

    @property
    def name(self) -> str:
        """The id in result paths: the dataset, or <dataset>+<variant>."""
        return experiment_name(self.dataset, self.setting)

    @property
    def uses_ground(self) -> bool:
        return self.height == "above_ground"

    def feature_names(self, configured) -> list[str] | None:
        """The feature list of this experiment: the configured one (None: Table 2.2's), with
        height_above_ground in place of height when ``height`` says so."""
        if not self.uses_ground:
            return None if configured is None else list(configured)
        names = list(configured or CHAPTER2_FEATURES)
        return [HEIGHTS[self.height] if n == "height" else n for n in names]

    def data_settings(self, feature_names) -> dict[str, Any]:
        """What a training job's result depends on besides its classifier's parameters."""
        names = self.feature_names(feature_names)
        return {"train_split": self.train, "neighbourhood": self.neighbourhood,
                "sample": self.sample, "seed": self.seed, "feature_names": names,
                "normalisation": self.normalisation, "height": self.height,
                "ground": dict(self.ground or {}) if self.uses_ground else None,
                "setting": self.setting, "setting_label": self.setting_label}


def setting_label(overrides: Mapping[str, Any]) -> str:
    """How tables print a variant: its label, else what it changes."""
    if overrides.get("label"):
        return str(overrides["label"])
    parts = [SETTING_LABELS[k][overrides[k]] for k in SETTING_LABELS if k in overrides]
    return ", ".join(parts) or "variant"


def _scales(spec: str) -> list[str]:
    return list(Neighbourhood.parse(spec).scales)


def _run_splits(config: Mapping[str, Any], name: str) -> list[str]:
    options = config["datasets"][name] or {}
    return list(options.get("splits") or load_dataset(name, config.get("dataset_dirs")).splits)


class ClassicPlan:
    """The Chapter 2 grid of a validated config (``classic`` section, defaults filled)."""

    def __init__(self, config: Mapping[str, Any], where: str = "config", *, check_builds: bool = True):
        """``check_builds``: build each classifier to check its parameters (and import
        scikit-learn for it); a cluster job, whose config the main process checked, skips it."""
        section = validated("classic", config["classic"], f"{where} (classic)") \
            if config.get("classic") else {}
        self.where = where
        self.dataset_dirs = config.get("dataset_dirs")
        self.class_maps = {name: (options or {}).get("class_map")
                           for name, options in (config.get("datasets") or {}).items()}
        self._class_info: dict[str, dict[str, Any]] = {}
        self.raw = section
        self.feature_names = section.get("feature_names")
        self.classifiers: dict[str, dict] = {}
        for name, params in (section.get("classifiers") or {}).items():
            try:
                if check_builds:
                    build_classifier(name, params or {})
                else:
                    canonical_name(name)
            except ConfigError as exc:
                raise ConfigError(f"{where}: classic/classifiers/{name}: {exc}") from None
            self.classifiers[name] = dict(params or {})
        # thesis column order whatever the config's key order
        self.classifiers = {n: self.classifiers[n] for n in ORDER if n in self.classifiers}
        try:
            chapter2_columns("r1", self.feature_names)
        except ConfigError as exc:
            raise ConfigError(f"{where}: classic/feature_names: {exc}") from None
        self._check_computed(config)
        self.experiments: dict[str, Experiment] = {}
        # per dataset: the validation that chooses which setting its thesis tables show
        self.choices: dict[str, Choice] = {}
        for name, exp in (section.get("experiments") or {}).items():
            base = self._experiment(name, exp, config, f"{where}: classic/experiments/{name}")
            self.experiments[base.name] = base
            variants = [self._variant(base, exp, variant, overrides, config)
                        for variant, overrides in (exp.get("variants") or {}).items()]
            self.experiments.update((e.name, e) for e in variants)
            choice = plan_choice(exp.get("choose"), base, variants, classifiers=list(self.classifiers),
                                 feature_names=self.feature_names,
                                 key=f"{where}: classic/experiments/{name}/choose")
            if choice is not None:
                self.choices[name] = choice
        for e in self.experiments.values():
            if e.uses_ground and "height_above_ground" not in e.feature_names(self.feature_names):
                raise ConfigError(f"{where}: classic/experiments/{e.name}: height above_ground "
                                  "replaces height, which classic/feature_names lacks")
        self.importance = dict(section.get("importance") or {})
        self.importance.setdefault("classifier", "rf")
        self.report = dict(section.get("report") or {})

    def _variant(self, base: Experiment, exp: Mapping[str, Any], variant: str,
                 overrides: Mapping[str, Any], config: Mapping[str, Any]) -> Experiment:
        """One comparison variant of ``base``: the experiment's keys with its overrides."""
        key = f"{self.where}: classic/experiments/{base.dataset}/variants/{variant}"
        merged = {**exp, **{k: v for k, v in overrides.items() if k != "label"}}
        e = self._experiment(base.dataset, merged, config, key)
        e = dataclasses.replace(e, setting=variant, setting_label=setting_label(overrides))
        if (e.normalisation, e.height) == (base.normalisation, base.height):
            raise ConfigError(f"{key}: changes neither normalisation nor height")
        return e

    def _experiment(self, name: str, exp: Mapping[str, Any], config: Mapping[str, Any],
                    key: str) -> Experiment:
        """One experiment of the grid, checked against the run (messages name ``key``)."""
        if name not in config.get("datasets", {}):
            raise ConfigError(f"{key}: {name!r} is not among the run's datasets "
                              f"({sorted(config.get('datasets', {}))})")
        splits = _run_splits(config, name)
        for split in [exp["train"], *exp["test"]]:
            if split not in splits:
                raise ConfigError(f"{key}: split {split!r} is not converted by this run "
                                  f"(its splits: {splits})")
        if exp["train"] in exp["test"]:
            raise ConfigError(f"{key}: the train split {exp['train']!r} is also a test split")
        specs = (config.get("features") or {}).get(name) or []
        if exp["neighbourhood"] not in specs:
            raise ConfigError(f"{key}/neighbourhood: {exp['neighbourhood']!r} is not among "
                              f"features/{name} ({specs}): add it there so that its feature "
                              "tables are computed")
        scales = _scales(exp["neighbourhood"])
        if exp.get("supports"):
            try:
                supports = [scale_name(s) for s in exp["supports"]]
            except ConfigError as exc:
                raise ConfigError(f"{key}/supports: {exc}") from None
            missing = [s for s in supports if s not in scales]
            if missing:
                raise ConfigError(f"{key}/supports: {missing} are not scales of "
                                  f"{exp['neighbourhood']} ({scales})")
        else:
            supports = scales
        chosen = list(exp.get("classifiers") or self.classifiers)
        unknown = [c for c in chosen if c not in self.classifiers]
        if unknown:
            raise ConfigError(f"{key}/classifiers: {unknown} are not configured under "
                              f"classic/classifiers ({list(self.classifiers)})")
        return Experiment(
            dataset=name, train=exp["train"], tests=tuple(exp["test"]),
            neighbourhood=exp["neighbourhood"], supports=tuple(supports),
            sample=exp.get("sample", THESIS_TRAIN_SAMPLE),
            seed=int(exp.get("seed", config.get("seed", 0))),
            classifiers=tuple(c for c in self.classifiers if c in chosen),
            normalisation=exp.get("normalisation", DEFAULT_NORMALISATION),
            height=exp.get("height", "absolute"), ground=self._ground(exp, key))

    def _ground(self, exp: Mapping[str, Any], key: str) -> dict[str, float] | None:
        if exp.get("height", "absolute") != "above_ground":
            return None
        try:
            return asdict(GroundSettings(**(exp.get("ground") or {})))
        except ConfigError as exc:
            raise ConfigError(f"{key}: {exc}") from None

    # ------------------------------------------------------------------ checks

    def _check_computed(self, config: Mapping[str, Any]) -> None:
        run_names = config.get("feature_names")
        if run_names is None:
            return
        computed = set(registry.resolve(run_names))
        wanted = registry.resolve(list(self.feature_names or CHAPTER2_FEATURES))
        # height (z) and height_above_ground are read from the tiles (and the split's ground
        # model) when a feature table lacks them; nothing else is
        missing = [n for n in wanted if n not in computed
                   and n not in ("height", "height_above_ground")]
        if missing:
            raise ConfigError(f"{self.where}: classic/feature_names: {missing} are not computed "
                              f"by this run (feature_names: {run_names})")

    # ------------------------------------------------------------------ jobs

    def class_info(self, dataset: str) -> dict[str, Any]:
        """Class names of the dataset's class map in this run, and their LAS codes (or None)."""
        if dataset not in self._class_info:
            ds = load_dataset(dataset, self.dataset_dirs)
            cmap = ds.class_map(self.class_maps.get(dataset))
            self._class_info[dataset] = {"dataset": dataset, "class_map": cmap.name,
                                         "names": list(cmap.names),
                                         "ignore": cmap.ignore, "las_codes": las_codes(ds, cmap)}
        return dict(self._class_info[dataset])

    @staticmethod
    def threads(classifier: str, configured: int) -> int:
        """Threads of a classifier's jobs (``pcss.classic.sizing.job_threads``)."""
        return job_threads(classifier, configured)

    def params(self, classifier: str) -> dict[str, Any]:
        """The configured hyper-parameters of one classifier (registry defaults not included)."""
        return dict(self.classifiers[classifier])

    def train_cells(self) -> list[tuple[str, str, str]]:
        """(experiment, support, classifier) of every model."""
        return [(e.name, s, c) for e in self.experiments.values()
                for s in e.supports for c in e.classifiers]

    def evaluate_cells(self) -> list[tuple[str, str, str, str]]:
        """(experiment, test split, support, classifier) of every metrics document."""
        return [(e.name, t, s, c) for e in self.experiments.values()
                for t in e.tests for s in e.supports for c in e.classifiers]

    def importance_cells(self) -> list[tuple[str, str]]:
        """(experiment, support) for the experiments that train the importance classifier and
        may be shown in the thesis's figures: the defaults, and where a validation chooses, every
        eligible setting (the other variants are compared by their accuracy only)."""
        clf = self.importance["classifier"]
        return [(e.name, s) for e in self.experiments.values()
                if clf in e.classifiers and e.name in self.shown_experiments(e.dataset)
                for s in e.supports]

    def ground_cells(self) -> list[tuple[str, str]]:
        """(dataset, split) of every ground model an experiment needs."""
        return list(dict.fromkeys((e.dataset, split) for e in self.experiments.values()
                                  if e.uses_ground for split in (e.train, *e.tests)))

    def ground_settings(self, dataset: str) -> dict[str, float]:
        """The ground settings of a dataset's splits (its variants inherit the experiment's)."""
        return next(dict(e.ground) for e in self.experiments.values()
                    if e.dataset == dataset and e.uses_ground)

    def shown_experiments(self, dataset: str) -> list[str]:
        """The experiments a thesis table of ``dataset`` may show: the eligible candidates of
        its validation (the job's choice document says which), or its default alone."""
        choice = self.choices.get(dataset)
        if choice is None:
            return [dataset]
        return [experiment_name(dataset, c.setting) for c in choice.candidates if c.eligible]

    def area_cells(self, experiment: str, area: str) -> list[tuple[str, str]]:
        """(support, classifier) of one test area of an experiment."""
        e = self.experiments[experiment]
        return [(s, c) for s in e.supports for c in e.classifiers]
