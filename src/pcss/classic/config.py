"""The Chapter 2 grid of a run config (key ``classic``): checks, experiments, jobs, report items.

``workflow/schemas/classic.schema.yaml`` describes the section and fills its defaults;
``check_classic`` then checks what a schema cannot (every message names the key):

- each experiment names a dataset of the run, splits that the run converts, a feature spec
  listed for that dataset under ``features:``, and supports that are scales of that spec;
- every classifier's parameters build (unknown names and bad values are errors now, not
  inside a job), the per-experiment classifier lists are among ``classifiers``;
- the feature names resolve and are computed by the run (``feature_names``);
- report sections are well formed (``pcss.report.tables.check_sections``).

``ClassicPlan(config)`` is what the workflow reads: the experiments with their defaults, the
(dataset, support, classifier) training cells, the evaluation and importance cells, one
classifier's parameters (and only its own, so that changing them touches only its jobs), and the
report items (tables and figures with their file stems, titles and thesis numbers). It knows
no paths and nothing of Snakemake.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Mapping

from pcss.errors import ConfigError

# Thesis OA table -> its precision/recall/F1 figure and its top-down best/worst figure(s).
PRF_FIGURE = {"2.3": "2.12", "2.4": "2.13", "2.5": "2.14", "2.6": "2.15"}
TOPDOWN_FIGURE = {"2.3": "2.6", "2.4": "2.7-2.8", "2.5": "2.9", "2.6": "2.10-2.11"}
IMPORTANCE_FIGURE = "2.16"

# The classifiers whose jobs get the configured threads (threads.train): the forest's trees
# and KNN's queries run in parallel (n_jobs). The others get one: GaussianNB and the tree are
# single-threaded, and LDA, LR, MLP and the SGD SVM gain nothing from more BLAS threads on 13
# columns (measured on 200,000 x 13 points, 2 cores: LR 1.4 s on one thread, 8.6 s on two;
# LDA, MLP, SGD within 5%), so one-thread jobs run side by side instead.
MULTI_THREADED = frozenset({"rf", "knn"})

# ASPRS LAS classification codes by class name, for models whose dataset labels are not LAS
# codes (PLY, text): a three-class model still writes building 6 / vegetation 5 / ground 2.
ASPRS_CODES = {"unclassified": 1, "ground": 2, "low_vegetation": 3, "medium_vegetation": 4,
               "high_vegetation": 5, "vegetation": 5, "building": 6, "noise": 7, "low_point": 7,
               "water": 9, "rail": 10, "road": 11, "road_surface": 11, "wire": 14,
               "transmission_tower": 15, "bridge": 17}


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

    def data_settings(self, feature_names) -> dict[str, Any]:
        """What a training job's result depends on besides its classifier's parameters."""
        return {"train_split": self.train, "neighbourhood": self.neighbourhood,
                "sample": self.sample, "seed": self.seed,
                "feature_names": None if feature_names is None else list(feature_names)}


@dataclass(frozen=True)
class ReportItem:
    """One table or figure of the Chapter 2 report."""

    stem: str              # file name without extension
    kind: str              # oa, f1, times, prf, topdown, importance
    title: str
    dataset: str | None = None
    area: str | None = None
    thesis: str | None = None           # the thesis's table / figure number, if any
    section: Mapping[str, Any] | None = None
    variant: str | None = None          # importance: impurity | permutation


def _scales(spec: str) -> list[str]:
    from pcss.features.neighbourhoods import Neighbourhood

    return list(Neighbourhood.parse(spec).scales)


def _run_splits(config: Mapping[str, Any], name: str) -> list[str]:
    from pcss.datasets.registry import load_dataset

    options = config["datasets"][name] or {}
    return list(options.get("splits") or load_dataset(name, config.get("registry")).splits)


def check_classic(config: Mapping[str, Any], where: str = "config") -> None:
    """Cross-check the ``classic`` section of a schema-validated config (see module docstring).

    Does nothing when the section is absent. Raises ConfigError naming the key.
    """
    if not config.get("classic"):
        return
    ClassicPlan(config, where)


class ClassicPlan:
    """The Chapter 2 grid of a validated config (``classic`` section, defaults filled)."""

    def __init__(self, config: Mapping[str, Any], where: str = "config"):
        from pcss.classic.classifiers import ORDER, build_classifier
        from pcss.classic.data import scale_columns, scale_name

        section = dict(config.get("classic") or {})
        self.where = where
        self.registry = config.get("registry")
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
            scale_columns("r1", self.feature_names)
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
            from pcss.classic.experiment import THESIS_TRAIN_SAMPLE

            self.experiments[name] = Experiment(
                dataset=name, train=exp["train"], tests=tuple(exp["test"]),
                neighbourhood=exp["neighbourhood"], supports=tuple(supports),
                sample=exp.get("sample", THESIS_TRAIN_SAMPLE),
                seed=int(exp.get("seed", config.get("seed", 0))),
                classifiers=tuple(c for c in self.classifiers if c in chosen))
        self.importance = dict(section.get("importance") or {})
        self.importance.setdefault("classifier", "rf")
        report = dict(section.get("report") or {})
        self.topdown_max_points = int(report.get("topdown_max_points", 400_000))
        self.sections = self._sections(report, where)

    # ------------------------------------------------------------------ checks

    def _check_computed(self, config: Mapping[str, Any]) -> None:
        from pcss.classic.data import CHAPTER2_FEATURES
        from pcss.features import registry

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

    @staticmethod
    def _sections(report: Mapping[str, Any], where: str) -> list[dict[str, Any]]:
        from pcss.report.tables import DEFAULT_SECTIONS, check_sections

        try:
            return check_sections(report.get("thesis_tables") or list(DEFAULT_SECTIONS))
        except ConfigError as exc:
            raise ConfigError(f"{where}: classic/{exc}") from None

    # ------------------------------------------------------------------ jobs

    def class_info(self, dataset: str) -> dict[str, Any]:
        """Class names of the dataset's class map in this run, and their LAS codes (or None)."""
        if dataset not in self._class_info:
            from pcss.datasets.registry import load_dataset

            ds = load_dataset(dataset, self.registry)
            cmap = ds.class_map(self.class_maps.get(dataset))
            self._class_info[dataset] = {"class_map": cmap.name, "names": list(cmap.names),
                                         "ignore": cmap.ignore, "las_codes": las_codes(ds, cmap)}
        return dict(self._class_info[dataset])

    @staticmethod
    def threads(classifier: str, configured: int) -> int:
        """Threads of a classifier's jobs: ``configured`` for RF and KNN, 1 for the others
        (see ``MULTI_THREADED``)."""
        return int(configured) if classifier in MULTI_THREADED else 1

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

    # ------------------------------------------------------------------ report

    def section(self, dataset: str, area: str) -> Mapping[str, Any] | None:
        from pcss.report.tables import section_for

        return section_for({"dataset": dataset, "test_area": area}, self.sections)

    def report_items(self) -> list[ReportItem]:
        """Every table and figure this grid makes (see ``chapter2_items``)."""
        return chapter2_items(self)


def _num(thesis_id: str) -> str:
    return thesis_id.replace(".", "_").replace("-", "_")


def chapter2_items(plan: ClassicPlan) -> list[ReportItem]:
    """Tables 2.3-2.9 and Figures 2.6-2.16 of a grid, as stems and titles.

    Per test area matched by a report section: its OA table (``table_2_3_<dataset>_<area>``),
    its F1 table (``table_2_7_...`` / ``table_2_8_...`` where the thesis has one, else
    ``f1_...``), its precision/recall/F1 figure (``figure_2_12_...``) and top-down figure
    (``figure_2_6_...``, best and worst run beside the ground truth). A test area no section
    matches gets the same four with no thesis values (``oa_``, ``f1_``, ``prf_``, ``topdown_``).
    Every test area also gets ``points_<dataset>_<area>``: per support, the points evaluated and
    those dropped (features undefined; test area and training split), so that the drop the
    thesis made silently is in the report. Per dataset with importance: ``figure_2_16_<dataset>`` (impurity) and
    ``figure_2_16_<dataset>_permutation``. Table 2.9 (``table_2_9``) when any area is matched.
    """
    from pcss.report.tables import TABLES

    items: list[ReportItem] = []
    matched = False
    for e in plan.experiments.values():
        for area in e.tests:
            tag = f"{e.dataset}_{area}"
            where = f"{e.dataset} {area}"
            sec = plan.section(e.dataset, area)
            items.append(ReportItem(f"points_{tag}", "points", "Points per support: evaluated, "
                                    f"and dropped because their features are undefined, {where}",
                                    e.dataset, area, None, sec))
            if sec is None:
                items += [
                    ReportItem(f"oa_{tag}", "oa", f"Overall accuracy (%), {where}", e.dataset, area),
                    ReportItem(f"f1_{tag}", "f1", f"F1 (%) of the best run, {where}", e.dataset, area),
                    ReportItem(f"prf_{tag}", "prf", f"Precision, recall and F1 per class, {where}",
                               e.dataset, area),
                    ReportItem(f"topdown_{tag}", "topdown",
                               f"Ground truth, best and worst prediction, {where}", e.dataset, area),
                ]
                continue
            matched = True
            spec = TABLES[sec["table"]]
            demo = " (demo variant)" if sec.get("demo") else ""
            thesis_name = spec.title.split(", ", 1)[-1]
            items.append(ReportItem(f"table_{_num(spec.id)}_{tag}", "oa",
                                    f"Table {spec.id} layout{demo}: overall accuracy (%), {where}"
                                    + (f" (thesis: {thesis_name})" if sec.get("demo") else ""),
                                    e.dataset, area, spec.id, sec))
            if spec.f1_table:
                f1 = TABLES[spec.f1_table]
                items.append(ReportItem(f"table_{_num(f1.id)}_{tag}", "f1",
                                        f"Table {f1.id} layout{demo}: F1 (%) beside previous studies, "
                                        f"{where}", e.dataset, area, f1.id, sec))
            else:
                items.append(ReportItem(f"f1_{tag}", "f1", f"F1 (%) of the best run, {where}",
                                        e.dataset, area, None, sec))
            prf, top = PRF_FIGURE[spec.id], TOPDOWN_FIGURE[spec.id]
            items.append(ReportItem(f"figure_{_num(prf)}_{tag}", "prf",
                                    f"Figure {prf} layout{demo}: precision, recall and F1 per class, "
                                    f"classifier and support, {where}", e.dataset, area, prf, sec))
            items.append(ReportItem(f"figure_{_num(top)}_{tag}", "topdown",
                                    f"Figure {top} layout{demo}: ground truth, best and worst "
                                    f"prediction, {where}", e.dataset, area, top, sec))
    for dataset in dict.fromkeys(d for d, _ in plan.importance_cells()):
        clf = plan.importance["classifier"].upper()
        items.append(ReportItem(f"figure_2_16_{dataset}", "importance",
                                f"Figure 2.16 layout: {clf} feature importance (mean decrease in "
                                f"impurity) per support, {dataset}", dataset, None,
                                IMPORTANCE_FIGURE, variant="impurity"))
        if plan.importance.get("permutation", True):
            items.append(ReportItem(f"figure_2_16_{dataset}_permutation", "importance",
                                    f"{clf} permutation importance (test accuracy drop) per "
                                    f"support, {dataset}", dataset, None, IMPORTANCE_FIGURE,
                                    variant="permutation"))
    if matched:
        items.append(ReportItem("table_2_9", "times", "Table 2.9 layout: training and testing "
                                "duration (s)", thesis="2.9"))
    return items


# ---------------------------------------------------------------------- class codes

def las_codes(dataset, class_map) -> list[int] | None:
    """LAS classification code per class index of ``class_map``, or None.

    - a dataset whose labels are LAS classifications (format ``las``): the smallest native
      code mapped to each class (Autzen: building 6, vegetation 5, ground 2);
    - otherwise the ASPRS code of each class name where every name has one (``ASPRS_CODES``);
    - otherwise None (``pcss predict`` then writes the class index).
    """
    codes: list[int] = []
    if getattr(dataset, "format", None) == "las":
        for index in range(len(class_map.names)):
            natives = [n for n, c in class_map.mapping.items() if c == index]
            if not natives or not 0 <= min(natives) <= 255:
                break
            codes.append(int(min(natives)))
        else:
            return codes
    names = [str(n).lower() for n in class_map.names]
    if all(n in ASPRS_CODES for n in names):
        return [ASPRS_CODES[n] for n in names]
    return None


# ---------------------------------------------------------------------- job sizes

# Bytes per training point a fitted model holds, by classifier (a fully grown forest keeps about
# one node per training point per tree; KNN keeps the points), for the jobs' mem_mb.
_MODEL_BYTES_PER_POINT = {"rf": 60.0, "dt": 60.0, "knn": 80.0}


def manifest_data_mb(manifests) -> float:
    """MiB of the feature tables and tiles that feature manifests list (FileNotFoundError while
    they are not there yet, which Snakemake takes as 'ask again later'). Cached per manifest
    and modification time: Snakemake re-evaluates the resources of every waiting job each time
    it schedules."""
    import os

    paths = [manifests] if isinstance(manifests, (str, bytes, os.PathLike)) else manifests
    return sum(_manifest_mb(str(m), os.stat(m).st_mtime_ns) for m in paths)


@functools.lru_cache(maxsize=4096)
def _manifest_mb(manifest: str, mtime_ns: int) -> float:
    import os

    from pcss.features.sets import read_feature_manifest

    features, tiles = read_feature_manifest(manifest)
    return sum(os.path.getsize(p) for p in [*features, *tiles]) / 2**20


def job_mem_mb(classifier: str, params: Mapping[str, Any], sample: int | None,
               data_mb: float, attempt: int = 1) -> int:
    """mem_mb of a train / evaluate / importance job: the data it reads (one support's columns
    of the feature tables, decompressed), the model, and 1.5 GB of interpreter and libraries;
    x1.5 per retry."""
    points = sample if sample is not None else data_mb * 2**20 / 300   # ~300 B per point on disk
    trees = int((params or {}).get("n_estimators", 100)) if classifier == "rf" else 1
    model = _MODEL_BYTES_PER_POINT.get(classifier, 0.0) * trees * points / 2**20
    return int((1500 + 0.5 * data_mb + model) * 1.5 ** (attempt - 1))
