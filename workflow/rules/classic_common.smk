# Helpers of the Chapter 2 stage (workflow/rules/classic.smk): the run's one plan, the report's
# catalogue and the input functions of its jobs. Kept apart from the stage's jobs, as the linter asks.
import dataclasses
import re

from pcss.classic.classifiers import ORDER as CLASSIC_ORDER
from pcss.classic.plan import ClassicPlan, experiment_name
from pcss.classic.sizing import job_mem_mb, manifest_data_mb
from pcss.report.chapter2 import TABLE_KINDS, chapter2_items, follows_choice
from pcss.report.tables import section_for
from pcss.workflow import report_sections


# The one plan of the stage, built once here (validate_config checked it at start-up).
CLASSIC = ClassicPlan(config, "the workflow config", check_builds=CHECK_BUILDS)
CLASSIC_SECTIONS = report_sections(config, "the workflow config")
CLASSIC_DEFAULTS = [e for e in CLASSIC.experiments.values() if e.setting is None]
CLASSIC_VARIANTS = [e for e in CLASSIC.experiments.values() if e.setting is not None]
CLASSIC_ITEMS = {
    item.stem: item
    for item in chapter2_items(
        [(e.dataset, t) for e in CLASSIC_DEFAULTS for t in e.tests],
        CLASSIC_SECTIONS,
        importance_datasets=[CLASSIC.experiments[x].dataset for x, _ in CLASSIC.importance_cells()],
        importance_method=CLASSIC.importance["classifier"],
        permutation=CLASSIC.importance.get("permutation", True),
        settings=[(e.dataset, t, e.setting, e.setting_label) for e in CLASSIC_VARIANTS for t in e.tests],
    )
}
CLASSIC_TABLES = [s for s, i in CLASSIC_ITEMS.items() if i.kind in TABLE_KINDS]
CLASSIC_FIGURES = [s for s, i in CLASSIC_ITEMS.items() if i.kind not in TABLE_KINDS]
CLASSIC_THREADS = config["threads"]["train"]
CLASSIC_NONE = "(?!x)x"   # a wildcard constraint nothing matches (no experiment in the config)
CLASSIC_CLASSIFIER = "|".join(CLASSIC_ORDER)
CLASSIC_TOPDOWN_MAX = int(CLASSIC.report.get("topdown_max_points", 400_000))


def classic_manifest(experiment, split):
    """The feature manifest an experiment reads for one split."""
    e = CLASSIC.experiments[experiment]
    return FEATURE_MANIFEST.format(dataset=e.dataset, split=split, nbhd=e.neighbourhood)


def classic_cells(experiment, classifier, supports=None, tests=None):
    """The files one train_evaluate_classic job writes, cell by cell: per support the model and
    its info, and per test split the metrics and predictions. With ``supports`` and ``tests``
    given, ``experiment`` and ``classifier`` may be wildcards ("{experiment}"): the rule's outputs."""
    e = CLASSIC.experiments.get(experiment)
    names = {"experiment": experiment, "classifier": classifier}
    return [{"scale": s,
             "model": MODEL.format(scale=s, **names) + ".pcssmodel",
             "info": MODEL.format(scale=s, **names) + ".json",
             "tests": [{"split": t, "metrics": METRICS.format(split=t, scale=s, **names),
                        "predictions": PREDICTIONS.format(split=t, scale=s, **names)}
                       for t in (tests or e.tests)]}
            for s in (supports or e.supports)]


def classic_cell_outputs(supports, tests):
    """The output patterns of the train_evaluate_classic rule for experiments of that layout."""
    cells = classic_cells("{experiment}", "{classifier}", supports, tests)
    return [f for c in cells for f in (c["model"], c["info"],
                                       *(x for t in c["tests"] for x in (t["metrics"], t["predictions"])))]


# One train_evaluate_classic rule per layout (supports, test splits) of the experiments, as a rule's
# outputs are fixed patterns, and the layout fixes how many files a job writes. The first
# layout's rule is train_evaluate_classic; another's is named after its test splits.
CLASSIC_LAYOUTS = {}
for _e in CLASSIC.experiments.values():
    CLASSIC_LAYOUTS.setdefault((tuple(_e.supports), tuple(_e.tests)), []).append(_e.name)


# The experiments whose forests' importances are reported, by their supports (importance_classic).
CLASSIC_IMPORTANCE_LAYOUTS = {}
for _x in dict.fromkeys(x for x, _ in CLASSIC.importance_cells()):
    CLASSIC_IMPORTANCE_LAYOUTS.setdefault(tuple(CLASSIC.experiments[_x].supports), []).append(_x)


def classic_layout_rule(index, tests):
    if index == 0:
        return "train_evaluate_classic"
    return "train_evaluate_classic_" + "_".join(re.sub(r"\W", "_", t) for t in tests) + f"_{index}"


def classic_ground(experiment, split):
    """The split's ground model where the experiment uses height above ground, else nothing."""
    e = CLASSIC.experiments[experiment]
    return [GROUND.format(dataset=e.dataset, split=split)] if e.uses_ground else []


# What each table and figure reads. An area's items: its metrics (all supports × classifiers);
# a top-down figure also the predictions, in the same order, and the split's manifest (its
# tiles give coordinates and ground truth); an importance figure its dataset's importances;
# Table 2.9 the metrics of every area a report section matches. Where a validation chooses the
# dataset's setting, a thesis table or figure reads every setting it may show (the eligible
# ones) and the choice document, which says which it shows.
CLASSIC_AREA_METRICS = {
    (e.name, a): [METRICS.format(experiment=e.name, split=a, scale=s, classifier=c)
                  for s, c in CLASSIC.area_cells(e.name, a)]
    for e in CLASSIC.experiments.values() for a in e.tests
}


def classic_choices(datasets):
    """The choice documents of those datasets that have one."""
    return [CHOICE.format(dataset=d) for d in dict.fromkeys(datasets) if d in CLASSIC.choices]


def classic_shown(item):
    """The experiments whose runs the item may show: its own, or every eligible setting."""
    if follows_choice(item):
        return CLASSIC.shown_experiments(item.dataset)
    return [experiment_name(item.dataset, item.setting)]


def classic_item_inputs(item):
    """The documents one table or figure reads (see above)."""
    if item.kind == "times":
        areas = [(e.dataset, a) for e in CLASSIC_DEFAULTS for a in e.tests
                 if section_for({"dataset": e.dataset, "split": a}, CLASSIC_SECTIONS)]
        return {"metrics": [m for d, a in areas for x in CLASSIC.shown_experiments(d)
                            for m in CLASSIC_AREA_METRICS[(x, a)]],
                "choices": classic_choices(d for d, _ in areas)}
    if item.kind == "importance":
        return {"importances": [IMPORTANCE.format(experiment=x, scale=s) for x, s in CLASSIC.importance_cells()
                                if CLASSIC.experiments[x].dataset == item.dataset],
                "choices": classic_choices([item.dataset])}
    if item.kind == "settings":
        return {"metrics": [m for e in CLASSIC.experiments.values() if e.dataset == item.dataset
                            and item.area in e.tests for m in CLASSIC_AREA_METRICS[(e.name, item.area)]]}
    shown = classic_shown(item)
    inputs = {"metrics": [m for x in shown for m in CLASSIC_AREA_METRICS[(x, item.area)]],
              "choices": classic_choices([item.dataset]) if follows_choice(item) else []}
    if item.kind == "topdown":
        inputs["predictions"] = [PREDICTIONS.format(experiment=x, split=item.area, scale=s, classifier=c)
                                 for x in shown for s, c in CLASSIC.area_cells(x, item.area)]
        inputs["manifest"] = classic_manifest(shown[0], item.area)
    return inputs


CLASSIC_INPUTS = {stem: classic_item_inputs(item) for stem, item in CLASSIC_ITEMS.items()}


# The report's jobs: one per dataset, and None for the items over every dataset (Table 2.9).
CLASSIC_REPORT_GROUPS = {}
for _stem, _item in CLASSIC_ITEMS.items():
    CLASSIC_REPORT_GROUPS.setdefault(_item.dataset, []).append(_stem)


def chapter2_outputs(stem):
    """The files of one table (CSV for the report, Markdown, LaTeX) or figure (PNG, SVG)."""
    item = CLASSIC_ITEMS[stem]
    table = item.kind in TABLE_KINDS
    shown = CLASSIC_INPUTS[stem].get("choices", [])
    labels = {"table" if table else "figure": stem, "title": item.title,
              "dataset": item.dataset or "all", "test area": item.area or "all",
              "thesis": (f"{'Table' if table else 'Figure'} {item.thesis}"
                         + (" (layout only: a stand-in dataset)" if (item.section or {}).get("demo") else ""))
              if item.thesis else "none",
              "setting shown": f"chosen by validation ({', '.join(shown)})" if shown else (item.setting or "default")}
    if item.kind == "importance":
        labels["importance"] = item.variant or "impurity"
    first = report(f"{CHAPTER2}/{stem}.{'csv' if table else 'png'}", caption=f"../report/chapter2_{item.kind}.rst",
                   category="Chapter 2", subcategory="Tables" if table else "Figures", labels=labels)
    rest = ("md", "tex") if table else ("svg",)
    return [first, *(f"{CHAPTER2}/{stem}.{ext}" for ext in rest)]


def chapter2_item_params(stem):
    """What the report script needs of one item: the item, its inputs, where it is written."""
    return {"item": dataclasses.asdict(CLASSIC_ITEMS[stem]), "inputs": CLASSIC_INPUTS[stem],
            "prefix": f"{CHAPTER2}/{stem}"}


def chapter2_group_inputs(stems):
    """Every document the items of one report job read, once."""
    files = []
    for stem in stems:
        for value in CLASSIC_INPUTS[stem].values():
            files.extend([value] if isinstance(value, str) else value)
    return list(dict.fromkeys(files))
