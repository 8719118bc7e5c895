# Chapter 2: classifiers × supports × datasets, evaluation, importance, thesis tables and figures.
#
#   train + test splits' feature manifests ──train_evaluate_classic──▶ per support of the experiment:
#       results/models/<experiment>/<support>/<classifier>.pcssmodel (+ .json), and per test split
#       results/metrics/<experiment>/<split>/<support>/<classifier>.json
#       results/predictions/<experiment>/<split>/<support>/<classifier>.parquet
#   forests + the test splits ──importance_classic──▶ results/importance/<experiment>/<support>.json (every support)
#   the train split's manifest ──choose_classic──▶ results/choice/<dataset>.json (experiments with
#     variants: which setting the thesis tables show, chosen on a validation block of the training
#     split; pcss.classic.validation)
#   a split's tiles ──ground_model──▶ results/ground/<dataset>/<split>.npz (height: above_ground only)
#
# <experiment> is the dataset for an experiment's default setting and <dataset>+<variant> for each
# of its comparison variants (another normalisation or height; pcss.classic.plan).
#   metrics / importances / predictions ──chapter2_report(_<dataset>)──▶ results/report/chapter2/<stem>.{csv,md,tex|png,svg}
#
# The grid is config `classic` (schema pcss/data/schemas/classic.schema.yaml; pcss.classic.plan),
# the report's catalogue pcss.report.chapter2. A
# train_evaluate_classic job's params are its own classifier's hyper-parameters and its dataset's
# data settings only, so changing one classifier's parameters reruns that classifier's jobs, then
# (their models being new) the importance jobs if it is the importance classifier, and the tables
# and figures that read them; nothing else. Every table and figure has a caption in
# workflow/report/, so `snakemake --report report.html` holds them all.
include: "classic_common.smk"


rule ground_model:
    input:
        tiles=lambda w: checkpoints.convert.get(dataset=w.dataset, split=w.split).output[0],
    output:
        GROUND,
    wildcard_constraints:
        dataset="|".join(dict.fromkeys(d for d, _ in CLASSIC.ground_cells())) or CLASSIC_NONE,
    params:
        settings=lambda w: CLASSIC.ground_settings(w.dataset),
    log:
        "logs/ground/{dataset}/{split}.log",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/ground.py"


# One job per (experiment, classifier): it trains the classifier at each of the experiment's
# supports and scores each model on every test split, in one process (the imports and the feature
# manifests once; 151 jobs of the demo became 34). Its params are that classifier's own
# hyper-parameters and the experiment's data settings only.
for _index, ((_supports, _tests), _experiments) in enumerate(CLASSIC_LAYOUTS.items()):

    rule:
        name:
            classic_layout_rule(_index, _tests)
        input:
            manifest=lambda w: classic_manifest(w.experiment, CLASSIC.experiments[w.experiment].train),
            ground=lambda w: classic_ground(w.experiment, CLASSIC.experiments[w.experiment].train),
            tests=lambda w: [classic_manifest(w.experiment, t) for t in CLASSIC.experiments[w.experiment].tests],
            test_grounds=lambda w: [g for t in CLASSIC.experiments[w.experiment].tests
                                    for g in classic_ground(w.experiment, t)],
        output:
            classic_cell_outputs(_supports, _tests),
        wildcard_constraints:
            experiment="|".join(map(re.escape, _experiments)),
            classifier=CLASSIC_CLASSIFIER,
        params:
            # only this classifier's own hyper-parameters: another classifier's change leaves this job be
            classifier_params=lambda w: CLASSIC.params(w.classifier),
            data=lambda w: CLASSIC.experiments[w.experiment].data_settings(CLASSIC.feature_names),
            classes=lambda w: CLASSIC.class_info(CLASSIC.experiments[w.experiment].dataset),
            cells=lambda w: classic_cells(w.experiment, w.classifier),
            tests=lambda w: list(CLASSIC.experiments[w.experiment].tests),
        log:
            "logs/classic/train_evaluate/{experiment}/{classifier}.log",
        threads: lambda w: CLASSIC.threads(w.classifier, CLASSIC_THREADS)
        resources:
            # one support's data in memory at a time: the largest split read
            mem_mb=lambda w, input, attempt: job_mem_mb(w.classifier, CLASSIC.params(w.classifier),
                                                        CLASSIC.experiments[w.experiment].sample,
                                                        max(manifest_data_mb(m) for m in [input.manifest, *input.tests]),
                                                        attempt),
            # 20 minutes per model and per evaluation, twice as long on a retry
            runtime=lambda w, attempt: 20 * len(CLASSIC.experiments[w.experiment].supports)
            * (1 + len(CLASSIC.experiments[w.experiment].tests)) * 2 ** (attempt - 1),
        conda:
            "../envs/pcss.yaml"
        script:
            "../scripts/train_evaluate_classic.py"


rule choose_classic:
    input:
        # the training split only: the test areas choose nothing
        manifest=lambda w: classic_manifest(w.dataset, CLASSIC.choices[w.dataset].train),
    output:
        CHOICE,
    wildcard_constraints:
        dataset="|".join(map(re.escape, CLASSIC.choices)) or CLASSIC_NONE,
    params:
        choice=lambda w: CLASSIC.choices[w.dataset].settings(),
        # only the validating classifier's own hyper-parameters
        classifier_params=lambda w: CLASSIC.params(CLASSIC.choices[w.dataset].classifier),
        classes=lambda w: CLASSIC.class_info(w.dataset),
    log:
        "logs/classic/choose/{dataset}.log",
    threads: lambda w: CLASSIC.threads(CLASSIC.choices[w.dataset].classifier, CLASSIC_THREADS)
    resources:
        mem_mb=lambda w, input, attempt: job_mem_mb(CLASSIC.choices[w.dataset].classifier,
                                                    CLASSIC.params(CLASSIC.choices[w.dataset].classifier),
                                                    CLASSIC.choices[w.dataset].sample,
                                                    manifest_data_mb(input.manifest), attempt),
        runtime=lambda w, attempt: 60 * 2 ** (attempt - 1),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/choose_classic.py"


# One job per experiment: the forest of each support, impurity and permutation importance on the
# pooled test splits (the test tables read once for all supports); one rule per layout of supports.
for _index, (_supports, _experiments) in enumerate(CLASSIC_IMPORTANCE_LAYOUTS.items()):

    rule:
        name:
            "importance_classic" if _index == 0 else f"importance_classic_{_index + 1}"
        input:
            models=lambda w: [MODEL.format(experiment=w.experiment, scale=s, classifier=CLASSIC.importance["classifier"])
                              + ".pcssmodel" for s in CLASSIC.experiments[w.experiment].supports],
            manifests=lambda w: [classic_manifest(w.experiment, t) for t in CLASSIC.experiments[w.experiment].tests],
            grounds=lambda w: [g for t in CLASSIC.experiments[w.experiment].tests for g in classic_ground(w.experiment, t)],
        output:
            [IMPORTANCE.replace("{scale}", s) for s in _supports],
        wildcard_constraints:
            experiment="|".join(map(re.escape, _experiments)),
        params:
            settings=CLASSIC.importance,
            seed=lambda w: CLASSIC.experiments[w.experiment].seed,
            tests=lambda w: list(CLASSIC.experiments[w.experiment].tests),
        log:
            "logs/classic/importance/{experiment}.log",
        threads: CLASSIC_THREADS
        resources:
            mem_mb=lambda w, input, attempt: job_mem_mb(CLASSIC.importance["classifier"],
                                                        CLASSIC.params(CLASSIC.importance["classifier"]),
                                                        CLASSIC.experiments[w.experiment].sample,
                                                        manifest_data_mb(input.manifests), attempt),
            runtime=lambda w, attempt: 20 * len(CLASSIC.experiments[w.experiment].supports) * 2 ** (attempt - 1),
        conda:
            "../envs/pcss.yaml"
        script:
            "../scripts/importance_classic.py"


# One report job per dataset writes all its tables and figures, and one more the tables over
# every dataset (Table 2.9); each file has its kind's caption (workflow/report/chapter2_<kind>.rst)
# and its own title, thesis table and shown setting as labels.
for _dataset, _stems in CLASSIC_REPORT_GROUPS.items():

    rule:
        name:
            "chapter2_report" if _dataset is None else f"chapter2_report_{_dataset}"
        input:
            chapter2_group_inputs(_stems),
        output:
            [f for stem in _stems for f in chapter2_outputs(stem)],
        params:
            report_items=[chapter2_item_params(stem) for stem in _stems],
            sections=CLASSIC_SECTIONS,
            max_points=CLASSIC_TOPDOWN_MAX,
            seed=config["seed"],
        log:
            "logs/classic/report/" + (_dataset or "all_datasets") + ".log",
        localrule: True
        conda:
            "../envs/pcss.yaml"
        script:
            "../scripts/report_chapter2.py"


DEFAULT_TARGETS.extend(
    [f"{CHAPTER2}/{stem}.{ext}" for stem in CLASSIC_TABLES for ext in ("csv", "md", "tex")]
    + [f"{CHAPTER2}/{stem}.{ext}" for stem in CLASSIC_FIGURES for ext in ("png", "svg")]
)
