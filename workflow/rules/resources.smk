# Resource sizing shared by the workflow's files: memory and run time as functions of a job's input
# size and of the attempt, so a job resubmitted after running out of memory or time (the SLURM
# profile's `retries`) asks for more. Locally, mem_mb only matters with `--resources mem_mb=...`
# and runtime not at all; on a cluster they become sbatch --mem and -t (docs/cluster.md).
#
#   (in a job's resources:)
#       mem_mb=mem_mb_for(3000),                 # constant, x1.5 per retry
#       runtime=runtime_for(10, per_gb=10),      # minutes: 10 + 10 per GB of input, x2 per retry
import os


def input_mb(input):
    """Total size of a job's input in MiB; a folder counts the files below it.

    A missing input raises FileNotFoundError, which Snakemake takes as "not known yet" and asks
    again once the job's input exists (checkpoint outputs, generated folders).
    """
    total = 0
    for path in input:
        path = str(path)
        if os.path.isdir(path):
            for root, _, files in os.walk(path):
                total += sum(os.path.getsize(os.path.join(root, f)) for f in files)
        else:
            total += os.path.getsize(path)
    return total / 2**20


def _sized(base, per_gb, cap, growth):
    def size(wildcards, input, attempt):
        value = base + (per_gb * input_mb(input) / 1024 if per_gb else 0)
        value *= growth ** (attempt - 1)
        return int(min(value, cap) if cap else value)

    return size


def mem_mb_for(base, per_gb=0, cap=None, growth=1.5):
    """mem_mb: base MB plus per_gb MB per GiB of input, times growth per retry, at most cap."""
    return _sized(base, per_gb, cap, growth)


def runtime_for(base, per_gb=0, cap=None, growth=2):
    """runtime (minutes): base plus per_gb minutes per GiB of input, times growth per retry."""
    return _sized(base, per_gb, cap, growth)


def gpu_partition(wildcards):
    """The SLURM partition of GPU jobs: $PCSS_SLURM_GPU_PARTITION, else the CPU one."""
    return os.environ.get("PCSS_SLURM_GPU_PARTITION") or os.environ.get("PCSS_SLURM_PARTITION", "")


def gpu_resources(gpus=1, cpus_per_gpu=4):
    """Resources of a deep-learning job, to unpack into its resources (`resources: **gpu_resources(), mem_mb=...`.

    On SLURM: sbatch --gpus=<gpus> --cpus-per-gpu=<cpus_per_gpu> in the partition that
    PCSS_SLURM_GPU_PARTITION names (profiles/slurm sets a rule's gpu_model, runtime or another
    partition with set-resources). Locally the job runs as any other (device: auto picks CUDA
    when there is one); `--resources gpu=1` makes Snakemake run one GPU job at a time.
    """
    return {"gpu": gpus, "cpus_per_gpu": cpus_per_gpu, "slurm_partition": gpu_partition}
