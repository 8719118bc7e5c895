# Chapter 4, first half: feature ranking, selection, subsets and their input tables.
#
#   feature manifests of the scored split(s) ──rank──▶ scores.json (+ scoring.json: what was read)
#   scores + subsets config ──select_features──▶ selection.json, subsets.json
#   scores + selection ──ranking_figures──▶ figures/<dataset>_<method>.png (Figures 4.2-4.4)
#   subsets.json + a split's feature manifest ──subset──▶ results/subsets/<dataset>/<split>/<subset>/
#                                                         <tile>.parquet per tile + manifest.json
#
# Scoring (minutes on a full dataset) is a job of its own, so changing a selection or a subset
# in config/subsets/<dataset>.yaml reruns only the cheap steps: rank reruns when its scorer
# settings change (params), not when the file does. A subset table job reads subsets.json as
# ancient() and gets its column list as a param, so adding a subset or changing one selection
# writes only the tables whose columns changed, and the network jobs reading the others stay
# done. select_features is a checkpoint so those column lists can be read before the jobs run.


include: "ranking_common.smk"


wildcard_constraints:
    method="[a-z0-9]+",
    subset="[A-Za-z_][A-Za-z0-9_]*",


rule rank:
    input:
        unpack(rank_inputs),
    output:
        scores=f"{RANKING}/scores.json",
        scoring=f"{RANKING}/scoring.json",
    wildcard_constraints:
        dataset=RANKING_DATASETS,
    params:
        columns=lambda w: list(RANKING_PLANS[w.dataset].subsets.feature_columns),
        scorers=lambda w: scorer_settings(w.dataset),
        label=lambda w: RANKING_PLANS[w.dataset].subsets.label,
        ignore_class=lambda w: RANKING_PLANS[w.dataset].subsets.ignore_class,
        max_points=lambda w: RANKING_PLANS[w.dataset].max_points,
        seed=lambda w: RANKING_PLANS[w.dataset].seed,
    priority: RANKING_PRIORITY
    log:
        "logs/ranking/{dataset}/{nbhd}/rank.log",
    threads: RANKING_THREADS
    resources:
        # about 3.5x the Parquet input in memory (float64 matrix, ReliefF's scaled copy, kd-trees)
        mem_mb=mem_mb_for(2000, per_gb=4000),
        runtime=runtime_for(20, per_gb=60),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/rank.py"


checkpoint select_features:
    input:
        scores=f"{RANKING}/scores.json",
        scoring=f"{RANKING}/scoring.json",
        config=lambda w: RANKING_PLANS[w.dataset].subsets_file,
    output:
        # subsets first: a param reading it waits for the checkpoint's first output
        subsets=f"{RANKING}/subsets.json",
        selection=f"{RANKING}/selection.json",
    wildcard_constraints:
        dataset=RANKING_DATASETS,
    priority: RANKING_PRIORITY
    log:
        "logs/ranking/{dataset}/{nbhd}/select.log",
    localrule: True
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/select_features.py"


rule ranking_figures:
    input:
        scores=f"{RANKING}/scores.json",
        selection=f"{RANKING}/selection.json",
    output:
        png=report(
            f"{RANKING}/figures/{{dataset}}_{{method}}.png",
            caption="../report/ranking_figure.rst",
            category="Chapter 4",
            subcategory="Feature rankings",
            labels={"dataset": "{dataset}", "neighbourhood": "{nbhd}", "scorer": "{method}"},
        ),
        svg=f"{RANKING}/figures/{{dataset}}_{{method}}.svg",
    wildcard_constraints:
        dataset=RANKING_DATASETS,
    params:
        suffix=lambda w: RANKING_PLANS[w.dataset].subsets.column_suffix,
    log:
        "logs/ranking/{dataset}/{nbhd}/figure_{method}.log",
    localrule: True
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/ranking_figures.py"


rule subset:
    input:
        unpack(subset_inputs),
    output:
        directory(SUBSET),
    wildcard_constraints:
        dataset=RANKING_DATASETS,
    params:
        # The subset's columns: a changed list reruns this job (params trigger), a rewritten
        # subsets.json with the same list does not (ancient input).
        subset=subset_columns,
        label=lambda w: RANKING_PLANS[w.dataset].subsets.label,
        fill_undefined=lambda w: RANKING_PLANS[w.dataset].fill_undefined,
        keep=list(SUBSET_KEEP),
        dataset=lambda w: w.dataset,
        split=lambda w: w.split,
        neighbourhood=lambda w: RANKING_PLANS[w.dataset].neighbourhood,
    priority: RANKING_PRIORITY
    log:
        "logs/subsets/{dataset}/{split}/{subset}.log",
    threads: 1
    resources:
        mem_mb=mem_mb_for(3000),
        runtime=runtime_for(60),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/subset.py"


for _name, _plan in RANKING_PLANS.items():
    _base = ranking_dir(_name)
    DEFAULT_TARGETS.extend(f"{_base}/{f}.json" for f in ("scores", "selection", "subsets"))
    DEFAULT_TARGETS.extend(f"{_base}/figures/{_name}_{m}.png" for m in _plan.methods)
    DEFAULT_TARGETS.extend(SUBSET.format(dataset=_name, split=split, subset=s)
                           for split in _plan.materialise for s in _plan.subset_names)
