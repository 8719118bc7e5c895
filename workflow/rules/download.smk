# Acquisition of the real datasets: download each archive of a registry entry (resumable,
# verified), then extract it into the dataset's raw folder. The convert checkpoint waits for the
# extraction manifests only when the raw files are not already there (common.smk, raw_inputs).
# Offline, or for datasets that need registration, the download job fails with what to fetch
# and where to put it; `--keep-going` lets every other dataset's jobs run (docs/datasets.md).


wildcard_constraints:
    archive="[A-Za-z0-9][A-Za-z0-9._+-]*",


rule download:
    output:
        acquired("{dataset}", "downloads", "{archive}"),
    params:
        dataset_dirs=DATASET_DIRS,
    log:
        "logs/download/{dataset}/{archive}.log",
    # On a cluster the login node has the network; the transfer needs no compute.
    localrule: True
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/download.py"


rule extract:
    input:
        acquired("{dataset}", "downloads", "{archive}"),
    output:
        acquired("{dataset}", "extracted", "{archive}.json"),
    params:
        dataset_dirs=DATASET_DIRS,
    log:
        "logs/extract/{dataset}/{archive}.log",
    threads: 1
    resources:
        mem_mb=mem_mb_for(1000),
        runtime=runtime_for(30, per_gb=10),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/extract.py"
