# Chapter 2: classifiers × supports × datasets, evaluation, importance, thesis tables and figures.
#
#   train split's feature manifest ──train_classic──▶ results/models/<dataset>/<support>/<classifier>.pcssmodel (+ .json)
#   model + a test split's manifest ──evaluate_classic──▶ results/metrics/<dataset>/<split>/<support>/<classifier>.json
#                                                        results/predictions/<dataset>/<split>/<support>/<classifier>.parquet
#   forest + the test splits ──importance_classic──▶ results/importance/<dataset>/<support>.json
#   metrics / importances / predictions ──chapter2_table, chapter2_figure──▶ results/report/chapter2/<stem>.{csv,md,tex|png,svg}
#
# The grid is config `classic` (schema pcss/data/schemas/classic.schema.yaml; pcss.classic.plan),
# the report's catalogue pcss.report.chapter2. A
# train job's params are its own classifier's hyper-parameters and its dataset's data settings
# only, so changing one classifier's parameters reruns that classifier's train jobs, then (their
# model being new) its evaluate jobs, the importance jobs if it is the importance classifier, and
# the tables and figures that read them; nothing else. Every table and figure is one job with a
# caption in workflow/report/, so `snakemake --report report.html` holds them all.
import dataclasses
import re

from pcss.classic.classifiers import ORDER as CLASSIC_ORDER
from pcss.classic.plan import ClassicPlan
from pcss.classic.sizing import job_mem_mb, manifest_data_mb
from pcss.report.chapter2 import TABLE_KINDS, chapter2_items
from pcss.report.tables import section_for
from pcss.workflow import report_sections


# The one plan of the stage, built once here (validate_config checked it at start-up).
CLASSIC = ClassicPlan(config, "the workflow config")
CLASSIC_SECTIONS = report_sections(config, "the workflow config")
CLASSIC_ITEMS = {
    item.stem: item
    for item in chapter2_items(
        [(e.dataset, t) for e in CLASSIC.experiments.values() for t in e.tests],
        CLASSIC_SECTIONS,
        importance_datasets=[d for d, _ in CLASSIC.importance_cells()],
        importance_method=CLASSIC.importance["classifier"],
        permutation=CLASSIC.importance.get("permutation", True),
    )
}
CLASSIC_TABLES = [s for s, i in CLASSIC_ITEMS.items() if i.kind in TABLE_KINDS]
CLASSIC_FIGURES = [s for s, i in CLASSIC_ITEMS.items() if i.kind not in TABLE_KINDS]
CLASSIC_THREADS = config["threads"]["train"]
CLASSIC_NONE = "(?!x)x"   # a wildcard constraint nothing matches (no experiment in the config)
CLASSIC_SCALE = "[rkm][0-9.]+"
CLASSIC_CLASSIFIER = "|".join(CLASSIC_ORDER)
CLASSIC_TOPDOWN_MAX = int(CLASSIC.report.get("topdown_max_points", 400_000))


rule train_classic:
    input:
        manifest=lambda w: FEATURE_MANIFEST.format(dataset=w.dataset, split=CLASSIC.experiments[w.dataset].train,
                                                   nbhd=CLASSIC.experiments[w.dataset].neighbourhood),
    output:
        model=f"{MODEL}.pcssmodel",
        info=f"{MODEL}.json",
    wildcard_constraints:
        dataset="|".join(CLASSIC.experiments) or CLASSIC_NONE,
        scale=CLASSIC_SCALE,
        classifier=CLASSIC_CLASSIFIER,
    params:
        # only this classifier's own hyper-parameters: another classifier's change leaves this job be
        classifier_params=lambda w: CLASSIC.params(w.classifier),
        data=lambda w: CLASSIC.experiments[w.dataset].data_settings(CLASSIC.feature_names),
        classes=lambda w: CLASSIC.class_info(w.dataset),
    log:
        "logs/classic/train/{dataset}/{scale}/{classifier}.log",
    threads: lambda w: CLASSIC.threads(w.classifier, CLASSIC_THREADS)
    resources:
        mem_mb=lambda w, input, attempt: job_mem_mb(w.classifier, CLASSIC.params(w.classifier),
                                                    CLASSIC.experiments[w.dataset].sample,
                                                    manifest_data_mb(input.manifest), attempt),
        runtime=lambda w, attempt: 60 * 2 ** (attempt - 1),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/train_classic.py"


rule evaluate_classic:
    input:
        model=f"{MODEL}.pcssmodel",
        manifest=lambda w: FEATURE_MANIFEST.format(dataset=w.dataset, split=w.split,
                                                   nbhd=CLASSIC.experiments[w.dataset].neighbourhood),
    output:
        metrics=METRICS,
        predictions=PREDICTIONS,
    wildcard_constraints:
        dataset="|".join(CLASSIC.experiments) or CLASSIC_NONE,
        scale=CLASSIC_SCALE,
        classifier=CLASSIC_CLASSIFIER,
    log:
        "logs/classic/evaluate/{dataset}/{split}/{scale}/{classifier}.log",
    threads: lambda w: CLASSIC.threads(w.classifier, CLASSIC_THREADS)
    resources:
        mem_mb=lambda w, input, attempt: job_mem_mb(w.classifier, CLASSIC.params(w.classifier),
                                                    CLASSIC.experiments[w.dataset].sample,
                                                    manifest_data_mb(input.manifest), attempt),
        runtime=lambda w, attempt: 60 * 2 ** (attempt - 1),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/evaluate_classic.py"


rule importance_classic:
    input:
        model=lambda w: MODEL.format(dataset=w.dataset, scale=w.scale,
                                     classifier=CLASSIC.importance["classifier"]) + ".pcssmodel",
        manifests=lambda w: [FEATURE_MANIFEST.format(dataset=w.dataset, split=t,
                                                     nbhd=CLASSIC.experiments[w.dataset].neighbourhood)
                             for t in CLASSIC.experiments[w.dataset].tests],
    output:
        IMPORTANCE,
    wildcard_constraints:
        dataset="|".join(d for d, _ in CLASSIC.importance_cells()) or CLASSIC_NONE,
        scale=CLASSIC_SCALE,
    params:
        settings=CLASSIC.importance,
        seed=lambda w: CLASSIC.experiments[w.dataset].seed,
        tests=lambda w: list(CLASSIC.experiments[w.dataset].tests),
    log:
        "logs/classic/importance/{dataset}/{scale}.log",
    threads: CLASSIC_THREADS
    resources:
        mem_mb=lambda w, input, attempt: job_mem_mb(CLASSIC.importance["classifier"],
                                                    CLASSIC.params(CLASSIC.importance["classifier"]),
                                                    CLASSIC.experiments[w.dataset].sample,
                                                    manifest_data_mb(input.manifests), attempt),
        runtime=lambda w, attempt: 60 * 2 ** (attempt - 1),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/importance_classic.py"


# What each table and figure reads. An area's items: its metrics (all supports × classifiers);
# a top-down figure also the predictions, in the same order, and the split's manifest (its
# tiles give coordinates and ground truth); an importance figure its dataset's importances;
# Table 2.9 the metrics of every area a report section matches.
CLASSIC_AREA_METRICS = {
    (e.dataset, a): [METRICS.format(dataset=e.dataset, split=a, scale=s, classifier=c)
                     for s, c in CLASSIC.area_cells(e.dataset, a)]
    for e in CLASSIC.experiments.values() for a in e.tests
}
CLASSIC_INPUTS = {
    item.stem: (
        {"metrics": [m for (d, a), ms in CLASSIC_AREA_METRICS.items()
                     if section_for({"dataset": d, "split": a}, CLASSIC_SECTIONS) for m in ms]}
        if item.kind == "times"
        else {"importances": [IMPORTANCE.format(dataset=d, scale=s) for d, s in CLASSIC.importance_cells()
                              if d == item.dataset]}
        if item.kind == "importance"
        else {
            "metrics": CLASSIC_AREA_METRICS[(item.dataset, item.area)],
            "predictions": [PREDICTIONS.format(dataset=item.dataset, split=item.area, scale=s, classifier=c)
                            for s, c in CLASSIC.area_cells(item.dataset, item.area)],
            "manifest": FEATURE_MANIFEST.format(dataset=item.dataset, split=item.area,
                                                nbhd=CLASSIC.experiments[item.dataset].neighbourhood),
        }
        if item.kind == "topdown"
        else {"metrics": CLASSIC_AREA_METRICS[(item.dataset, item.area)]}
    )
    for item in CLASSIC_ITEMS.values()
}


rule chapter2_table:
    input:
        unpack(lambda w: CLASSIC_INPUTS[w.stem]),
    output:
        csv=report(
            f"{CHAPTER2}/{{stem}}.csv",
            caption="../report/chapter2_table.rst",
            category="Chapter 2",
            subcategory="Tables",
            labels=lambda w: {"table": CLASSIC_ITEMS[w.stem].stem,
                              "dataset": CLASSIC_ITEMS[w.stem].dataset or "all",
                              "test area": CLASSIC_ITEMS[w.stem].area or "all"},
        ),
        md=f"{CHAPTER2}/{{stem}}.md",
        tex=f"{CHAPTER2}/{{stem}}.tex",
    wildcard_constraints:
        stem="|".join(map(re.escape, CLASSIC_TABLES)) or CLASSIC_NONE,
    params:
        item=lambda w: dataclasses.asdict(CLASSIC_ITEMS[w.stem]),
        title=lambda w: CLASSIC_ITEMS[w.stem].title,
        sections=CLASSIC_SECTIONS,
    log:
        "logs/classic/report/{stem}.log",
    localrule: True
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/report_chapter2.py"


rule chapter2_figure:
    input:
        unpack(lambda w: CLASSIC_INPUTS[w.stem]),
    output:
        png=report(
            f"{CHAPTER2}/{{stem}}.png",
            caption="../report/chapter2_figure.rst",
            category="Chapter 2",
            subcategory="Figures",
            labels=lambda w: {"figure": CLASSIC_ITEMS[w.stem].stem,
                              "dataset": CLASSIC_ITEMS[w.stem].dataset or "all",
                              "test area": CLASSIC_ITEMS[w.stem].area or "all"},
        ),
        svg=f"{CHAPTER2}/{{stem}}.svg",
    wildcard_constraints:
        stem="|".join(map(re.escape, CLASSIC_FIGURES)) or CLASSIC_NONE,
    params:
        item=lambda w: dataclasses.asdict(CLASSIC_ITEMS[w.stem]),
        title=lambda w: CLASSIC_ITEMS[w.stem].title,
        max_points=CLASSIC_TOPDOWN_MAX,
        seed=config["seed"],
    log:
        "logs/classic/report/{stem}.log",
    localrule: True
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/report_chapter2.py"


DEFAULT_TARGETS.extend(
    [f"{CHAPTER2}/{stem}.{ext}" for stem in CLASSIC_TABLES for ext in ("csv", "md", "tex")]
    + [f"{CHAPTER2}/{stem}.{ext}" for stem in CLASSIC_FIGURES for ext in ("png", "svg")]
)
