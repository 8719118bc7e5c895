# Raw data → canonical tiles: synthetic scene generation, conversion + tiling, per-class summary.

wildcard_constraints:
    dataset="[A-Za-z0-9_]+",
    split="[A-Za-z0-9_]+",


rule synthetic_scene:
    output:
        directory(RAW),
    wildcard_constraints:
        dataset="|".join(SYNTHETIC),
    params:
        part=lambda w: SYNTHETIC[w.dataset],
        options=lambda w: config["synthetic"].get(SYNTHETIC[w.dataset]) or {},
        street=config["synthetic"].get("mls") or {},
        seed=config["seed"],
    priority: lambda w: chain_priority(w.dataset)
    log:
        "logs/synthetic/{dataset}.log",
    threads: 1
    resources:
        mem_mb=mem_mb_for(4000),
        runtime=20,
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/synthetic_scene.py"


checkpoint convert:
    input:
        raw_inputs,
    output:
        directory(TILES),
    params:
        dataset_dirs=DATASET_DIRS,
        class_map=lambda w: class_map_name(w.dataset),
        chunk_points=config["chunk_points"],
    priority: lambda w: chain_priority(w.dataset)
    log:
        "logs/convert/{dataset}/{split}.log",
    threads: 1
    resources:
        # streaming: memory does not grow with the input (170-220 MB measured on the samples)
        mem_mb=mem_mb_for(3000),
        runtime=60,
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/convert.py"


rule summary:
    input:
        [TILES.format(dataset=d, split=s) for d, s in RUN_SPLITS],
    output:
        csv=f"{SUMMARY}.csv",
        md=f"{SUMMARY}.md",
    params:
        pairs=RUN_SPLITS,
    log:
        "logs/summary.log",
    localrule: True
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/summary.py"
