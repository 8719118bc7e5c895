# A one-rule workflow for .ci/slurm/check_slurm_run.py: a job that asks for a GPU the way the
# deep-learning rules do (workflow/rules/resources.smk: gpu_resources) must get one from SLURM,
# in the GPU partition, through profiles/slurm. It writes what SLURM gave it.
include: "../../workflow/rules/resources.smk"


rule gpu_probe:
    output:
        "gpu_probe.txt",
    threads: 1
    resources:
        **gpu_resources(gpus=1, cpus_per_gpu=1),
        mem_mb=500,
        runtime=5,
    shell:
        "for v in SLURM_JOB_ID SLURM_JOB_PARTITION SLURM_GPUS_ON_NODE CUDA_VISIBLE_DEVICES; do"
        " echo $v=$(printenv $v); done > {output}"
