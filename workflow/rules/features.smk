# Cloud tiles → feature tables: one job per (tile, neighbourhood spec); a manifest per split and spec.
wildcard_constraints:
    tile="[A-Za-z0-9_-]+",
    nbhd="[rkmd0-9.-]+",


rule features:
    input:
        tile="results/tiles/{dataset}/{split}/{tile}.parquet",
    output:
        "results/features/{dataset}/{split}/{nbhd}/{tile}.parquet",
    params:
        features=config["feature_names"],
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
        "results/features/{dataset}/{split}/{nbhd}/manifest.json",
    params:
        tiles=lambda w: f"results/tiles/{w.dataset}/{w.split}",
    log:
        "logs/features/{dataset}/{split}/{nbhd}/manifest.log",
    localrule: True
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/feature_set.py"


DEFAULT_TARGETS.extend(
    f"results/features/{name}/{split}/{spec}/manifest.json"
    for name, split in RUN_SPLITS
    for spec in config["features"].get(name, [])
)
