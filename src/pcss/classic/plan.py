"""The Chapter 2 grid of a run config (key ``classic``): checks, experiments, jobs.

The built-in ``classic`` schema describes the section and fills its defaults; ``ClassicPlan``
then checks what a schema cannot (every message names the key):

- each experiment names a dataset of the run, splits that the run converts, a feature spec
  listed for that dataset under ``features:``, and supports that are scales of that spec;
- every classifier's parameters build (unknown names and bad values are errors now, not
  inside a job), the per-experiment classifier lists are among ``classifiers``;
- the feature names resolve and are computed by the run (``feature_names``).

``ClassicPlan(config)`` is what the workflow reads: the experiments with their defaults, the
(dataset, support, classifier) training cells, the evaluation and importance cells, and one
classifier's parameters (and only its own, so that changing them touches only its jobs). It
knows no paths and nothing of Snakemake. The section's ``report`` settings are the report's
(``pcss.report.chapter2``), kept here as given.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from pcss.classic.classifiers import ORDER, build_classifier
from pcss.classic.codes import las_codes
from pcss.classic.data import CHAPTER2_FEATURES, THESIS_TRAIN_SAMPLE, chapter2_columns, scale_name
from pcss.classic.normalise import DEFAULT as DEFAULT_NORMALISATION
from pcss.classic.sizing import job_threads
from pcss.datasets.registry import load_dataset
from pcss.errors import ConfigError
from pcss.features import registry
from pcss.features.neighbourhoods import Neighbourhood
from pcss.schema import validated

@dataclass(frozen=True)
class Experiment:
    """One dataset's part of the grid, defaults applied."""

    dataset: str
    train: str
    tests: tuple[str, ...]
    neighbourhood: str
    supports: tuple[str, ...]       # scale names: r0.5, r1, ...
    sample: int | None
    seed: int
    classifiers: tuple[str, ...]
    normalisation: str = DEFAULT_NORMALISATION

    def data_settings(self, feature_names) -> dict[str, Any]:
        """What a training job's result depends on besides its classifier's parameters."""
        return {"train_split": self.train, "neighbourhood": self.neighbourhood,
                "sample": self.sample, "seed": self.seed,
                "feature_names": None if feature_names is None else list(feature_names),
                "normalisation": self.normalisation}


def _scales(spec: str) -> list[str]:
    return list(Neighbourhood.parse(spec).scales)


def _run_splits(config: Mapping[str, Any], name: str) -> list[str]:
    options = config["datasets"][name] or {}
    return list(options.get("splits") or load_dataset(name, config.get("dataset_dirs")).splits)


class ClassicPlan:
    """The Chapter 2 grid of a validated config (``classic`` section, defaults filled)."""

    def __init__(self, config: Mapping[str, Any], where: str = "config"):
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
                build_classifier(name, params or {})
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
        for name, exp in (section.get("experiments") or {}).items():
            key = f"{where}: classic/experiments/{name}"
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
            self.experiments[name] = Experiment(
                dataset=name, train=exp["train"], tests=tuple(exp["test"]),
                neighbourhood=exp["neighbourhood"], supports=tuple(supports),
                sample=exp.get("sample", THESIS_TRAIN_SAMPLE),
                seed=int(exp.get("seed", config.get("seed", 0))),
                classifiers=tuple(c for c in self.classifiers if c in chosen),
                normalisation=exp.get("normalisation", DEFAULT_NORMALISATION))
        self.importance = dict(section.get("importance") or {})
        self.importance.setdefault("classifier", "rf")
        self.report = dict(section.get("report") or {})

    # ------------------------------------------------------------------ checks

    def _check_computed(self, config: Mapping[str, Any]) -> None:
        run_names = config.get("feature_names")
        if run_names is None:
            return
        computed = set(registry.resolve(run_names))
        wanted = registry.resolve(list(self.feature_names or CHAPTER2_FEATURES))
        # height (z) is read from the tiles when a feature table lacks it; nothing else is
        missing = [n for n in wanted if n not in computed and n != "height"]
        if missing:
            raise ConfigError(f"{self.where}: classic/feature_names: {missing} are not computed "
                              f"by this run (feature_names: {run_names})")

    # ------------------------------------------------------------------ jobs

    def class_info(self, dataset: str) -> dict[str, Any]:
        """Class names of the dataset's class map in this run, and their LAS codes (or None)."""
        if dataset not in self._class_info:
            ds = load_dataset(dataset, self.dataset_dirs)
            cmap = ds.class_map(self.class_maps.get(dataset))
            self._class_info[dataset] = {"class_map": cmap.name, "names": list(cmap.names),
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
        """(dataset, support, classifier) of every model."""
        return [(e.dataset, s, c) for e in self.experiments.values()
                for s in e.supports for c in e.classifiers]

    def evaluate_cells(self) -> list[tuple[str, str, str, str]]:
        """(dataset, test split, support, classifier) of every metrics document."""
        return [(e.dataset, t, s, c) for e in self.experiments.values()
                for t in e.tests for s in e.supports for c in e.classifiers]

    def importance_cells(self) -> list[tuple[str, str]]:
        """(dataset, support) for the experiments that train the importance classifier."""
        clf = self.importance["classifier"]
        return [(e.dataset, s) for e in self.experiments.values() if clf in e.classifiers
                for s in e.supports]

    def area_cells(self, dataset: str, area: str) -> list[tuple[str, str]]:
        """(support, classifier) of one test area."""
        e = self.experiments[dataset]
        return [(s, c) for s in e.supports for c in e.classifiers]
