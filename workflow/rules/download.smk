# Acquisition of the real datasets: download each archive of a registry entry (resumable,
# verified), then extract it into the dataset's raw folder; and the real samples' files, only on
# the explicit target `snakemake samples` (each pinned to a commit, checked by its sha256).
# The convert checkpoint waits for the extraction manifests only when the raw files are not
# already there (common.smk, raw_inputs).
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


# One job per sample of the run with files missing; its outputs are only the missing files, so a
# file already there (in a folder PCSS_SHARED_DATA names) is never deleted to be fetched again.
for _name, _files in MISSING_SAMPLE_FILES.items():

    rule:
        name:
            f"fetch_sample_{_name}"
        output:
            _files,
        params:
            dataset=_name,
            dataset_dirs=DATASET_DIRS,
        log:
            f"logs/samples/{_name}.log",
        localrule: True
        conda:
            "../envs/pcss.yaml"
        script:
            "../scripts/fetch_sample.py"


rule samples:
    input:
        [f for files in MISSING_SAMPLE_FILES.values() for f in files],
