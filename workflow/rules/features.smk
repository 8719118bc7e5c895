# Cloud tiles → feature tables: one job per (tile, neighbourhood spec); a manifest per split and spec.
wildcard_constraints:
    tile="[A-Za-z0-9_-]+",
    nbhd="[rkmd0-9.-]+",


rule features:
    input:
        tile=TILE,
    output:
        FEATURE_TABLE,
    params:
        features=config["feature_names"],
    priority: lambda w: chain_priority(w.dataset)
    log:
        "logs/features/{dataset}/{split}/{nbhd}/{tile}.log",
    threads: config["threads"]["features"]
    resources:
        mem_mb=mem_mb_for(1000, per_gb=40960),
        runtime=30,
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/features.py"


rule feature_set:
    input:
        feature_tiles,
    output:
        FEATURE_MANIFEST,
    params:
        tiles=lambda w: TILES.format(dataset=w.dataset, split=w.split),
    priority: lambda w: chain_priority(w.dataset)
    log:
        "logs/features/{dataset}/{split}/{nbhd}/manifest.log",
    localrule: True
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/feature_set.py"


DEFAULT_TARGETS.extend(
    FEATURE_MANIFEST.format(dataset=name, split=split, nbhd=spec)
    for name, split in RUN_SPLITS
    for spec in config["features"].get(name, [])
)
