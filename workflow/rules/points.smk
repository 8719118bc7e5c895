# Chapter 4, second half: RandLA-Net and Superpoint Graph trained per feature subset, metrics on
# points, Tables 4.1-4.6 and Figures 4.5-4.10.
#
#   a subset's training split(s) ──train_points──▶ results/points/models/<dataset>/<subset>/<network>.safetensors
#                                                  (+ .json sidecar, .history.json; checkpoints under results/points/checkpoints/)
#   model + the subset's test split ──evaluate_points──▶ results/points/metrics/<dataset>/<split>/<subset>/<network>.json
#                                                        results/points/renders/<dataset>/<split>/<subset>/<network>.npz
#   metrics + renders ──chapter4_report──▶ results/report/chapter4/<dataset>/
#
# Superpoint Graph (network spg) partitions each split it reads once, for every subset:
#   a group of tiles ──partition──▶ results/superpoints/<dataset>/<split>/part<i>/<tile>.parquet
#   every part of a split ──superpoint_graph──▶ results/superpoints/<dataset>/<split>/graph.npz
#   graphs + the subset's splits ──train_spg──▶ results/points/models/<dataset>/<subset>/spg.safetensors
#   model + the test split's graph and subset ──evaluate_spg──▶ results/points/metrics/.../spg.json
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


rule partition:
    input:
        tiles=lambda w: [TILE.format(dataset=w.dataset, split=w.split, tile=t) for t in part_tiles(w)],
    output:
        directory(SUPERPOINT_PART),
    wildcard_constraints:
        dataset=SPG_DATASET,
    params:
        partition=lambda w: POINTS.partition_settings(),
        tiles=part_tiles,   # a regrouped split reruns its parts
    priority: POINTS_PRIORITY
    log:
        "logs/points/partition/{dataset}/{split}/part{part}.log",
    threads: POINTS_THREADS
    resources:
        mem_mb=mem_mb_for(1500, per_gb=20480),
        runtime=runtime_for(30, per_gb=60),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/partition.py"


rule superpoint_graph:
    input:
        superpoint_parts,
    output:
        SPG_GRAPH,
    wildcard_constraints:
        dataset=SPG_DATASET,
    params:
        tiles=lambda w: TILES.format(dataset=w.dataset, split=w.split),
        graph=lambda w: POINTS.graph_settings(),
    priority: POINTS_PRIORITY
    log:
        "logs/points/graph/{dataset}/{split}.log",
    resources:
        mem_mb=mem_mb_for(2000, per_gb=20480),
        runtime=runtime_for(30, per_gb=60),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/superpoint_graph.py"


rule train_spg:
    input:
        unpack(spg_train_inputs),
    output:
        model=f"{POINTS_MODEL}.safetensors",
        sidecar=f"{POINTS_MODEL}.json",
        history=f"{POINTS_MODEL}.history.json",
    wildcard_constraints:
        dataset=SPG_DATASET,
        network=SPG,
    params:
        settings=lambda w: POINTS.train_params(w.dataset, w.subset, SPG),
        checkpoints=lambda w: checkpoint_folder(POINTS_CHECKPOINTS.format(**w), POINTS.train_params(w.dataset, w.subset, SPG)),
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
        "../scripts/train_spg.py"


rule evaluate_spg:
    input:
        model=f"{POINTS_MODEL}.safetensors",
        sidecar=f"{POINTS_MODEL}.json",
        graph=lambda w: SPG_GRAPH.format(dataset=w.dataset, split=w.split),
        test=lambda w: SUBSET.format(dataset=w.dataset, split=w.split, subset=w.subset),
    output:
        metrics=POINTS_METRICS,
        render=POINTS_RENDER,
    wildcard_constraints:
        dataset=SPG_DATASET,
        network=SPG,
    params:
        seed=lambda w: POINTS.spg_train_config.seed,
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
        "../scripts/evaluate_spg.py"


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
