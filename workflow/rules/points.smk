# Chapter 4, second half: RandLA-Net trained per feature subset, metrics on points, Tables 4.1,
# 4.3, 4.5 and Figures 4.5, 4.7, 4.9 (Superpoint Graph's Tables 4.2, 4.4, 4.6: published values
# and "not run").
#
#   a subset's training split(s) ──train_points──▶ results/points/models/<dataset>/<subset>/<network>.safetensors
#                                                  (+ .json sidecar, .history.json; checkpoints under results/points/checkpoints/)
#   model + the subset's test split ──evaluate_points──▶ results/points/metrics/<dataset>/<split>/<subset>/<network>.json
#                                                        results/points/renders/<dataset>/<split>/<subset>/<network>.npz
#   metrics + renders ──chapter4_report──▶ results/report/chapter4/<dataset>/
#
# The subsets are the ranking stage's tables (results/subsets/, ranking.smk). The grid is config
# `points` (schema pcss/data/schemas/points.schema.yaml); trainings and evaluations ask the
# SLURM profile for a GPU.
include: "points_common.smk"


rule train_points:
    input:
        unpack(points_train_inputs),
    output:
        model=f"{POINTS_MODEL}.safetensors",
        sidecar=f"{POINTS_MODEL}.json",
        history=f"{POINTS_MODEL}.history.json",
    wildcard_constraints:
        dataset=POINTS_DATASET,
        network=POINTS_NETWORK,
    params:
        settings=lambda w: POINTS.train_params(w.dataset, w.subset, w.network),
        checkpoints=lambda w: checkpoint_folder(POINTS_CHECKPOINTS.format(**w), POINTS.train_params(w.dataset, w.subset, w.network)),
    priority: POINTS_PRIORITY
    log:
        "logs/points/train/{dataset}/{subset}/{network}.log",
    threads: POINTS_THREADS
    resources:
        **gpu_resources(cpus_per_gpu=POINTS_THREADS),
        mem_mb=mem_mb_for(6000),
        runtime=runtime_for(480),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/train_points.py"


rule evaluate_points:
    input:
        model=f"{POINTS_MODEL}.safetensors",
        sidecar=f"{POINTS_MODEL}.json",
        test=lambda w: SUBSET.format(dataset=w.dataset, split=w.split, subset=w.subset),
    output:
        metrics=POINTS_METRICS,
        render=POINTS_RENDER,
    wildcard_constraints:
        dataset=POINTS_DATASET,
        network=POINTS_NETWORK,
    params:
        seed=lambda w: POINTS.train_config.seed,
    log:
        "logs/points/evaluate/{dataset}/{split}/{subset}/{network}.log",
    threads: POINTS_THREADS
    resources:
        **gpu_resources(cpus_per_gpu=POINTS_THREADS),
        mem_mb=mem_mb_for(6000),
        runtime=runtime_for(120),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/evaluate_points.py"


rule chapter4_report:
    input:
        unpack(points_report_inputs),
    output:
        report(
            f"{CHAPTER4}/{{dataset}}/index.md",
            caption="../report/chapter4.rst",
            category="Chapter 4",
            labels=lambda w: {"dataset": w.dataset},
        ),
    wildcard_constraints:
        dataset=POINTS_DATASET,
    params:
        layout=lambda w: POINTS.experiments[w.dataset].report,
        split=lambda w: POINTS.experiments[w.dataset].test,
    log:
        "logs/points/report/{dataset}.log",
    localrule: True
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/report_chapter4.py"


DEFAULT_TARGETS.extend(f"{CHAPTER4}/{d}/index.md" for d, _ in POINTS.report_cells())
