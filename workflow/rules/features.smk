# Cloud tiles → feature tables: one job per (group of tiles, neighbourhood spec), the groups of at
# least feature_job_points points (pcss.io.tiles.tile_parts); a manifest per split and spec.
wildcard_constraints:
    tile="[A-Za-z0-9_-]+",
    nbhd="[rkmd0-9.-]+",
    part="[0-9]+",


rule features:
    input:
        tiles=lambda w: [TILE.format(dataset=w.dataset, split=w.split, tile=t) for t in part_tiles(w)],
    output:
        directory(FEATURE_PART),
    params:
        features=config["feature_names"],
        tiles=part_tiles,   # a regrouped split reruns its parts
    priority: lambda w: chain_priority(w.dataset)
    log:
        "logs/features/{dataset}/{split}/{nbhd}/part{part}.log",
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
        lambda w: feature_parts(w.dataset, w.split, w.nbhd),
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
