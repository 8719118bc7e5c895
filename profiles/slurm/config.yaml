# Run the workflow on a SLURM cluster through snakemake-executor-plugin-slurm (pinned in
# environment.lock). From the login node, in the checkout (docs/cluster.md has the details):
#
#   export PCSS_SLURM_PARTITION=<your CPU partition> PCSS_SLURM_ACCOUNT=<your account>
#   .venv/bin/snakemake --profile profiles/slurm                        # the demo
#   .venv/bin/snakemake --profile profiles/slurm --configfile config/thesis.yaml --keep-going
#
# The two placeholders: set the environment variables, or write your names in place of
# "$PCSS_SLURM_PARTITION" / "$PCSS_SLURM_ACCOUNT" below. An empty PCSS_SLURM_ACCOUNT submits
# without -A (clusters without accounts). Per-rule threads, mem_mb and runtime come from the
# rules themselves (workflow/rules/*.smk); this file only holds what is cluster-specific.
# Command-line options override this file; profiles/default/config.yaml (Snakemake's workflow
# profile, applied after this one) must not set the keys below.
executor: slurm
jobs: 100                        # SLURM jobs queued or running at once
latency-wait: 60                 # seconds to wait for outputs to show up on a network file system
retries: 1                       # one resubmission; mem_mb and runtime grow with `attempt`
local-cores: 2                   # localrules (downloads, summaries) run on the login node
max-status-checks-per-second: 1  # squeue/sacct calls: be kind to slurmctld
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true

# Every job gets these unless its rule says otherwise. slurm_partition / slurm_account: the
# placeholders. runtime in minutes (sbatch -t), mem_mb per job (sbatch --mem).
default-resources:
  slurm_partition: "$PCSS_SLURM_PARTITION"
  slurm_account: "$PCSS_SLURM_ACCOUNT"
  runtime: 60
  mem_mb: 2000

# Where a rule needs more on a cluster than its own resources say, or another partition: rule
# name, then resources (values may be Python expressions of input, threads and attempt).
# The deep-learning rules of later stages ask for GPUs with `**gpu_resources()` (sbatch --gpus,
# --cpus-per-gpu; workflow/rules/resources.smk) and go to $PCSS_SLURM_GPU_PARTITION; a GPU
# model, a longer limit or another partition for one of them goes here, e.g.
#   train_rangenet:
#     gpu_model: "a100"                            # --gpus=a100:1
#     runtime: 1440
#     slurm_partition: "$PCSS_SLURM_GPU_PARTITION"
set-resources:
  # A whole thesis split in one job (Dublin City: 260 million points), read and tiled over a
  # cluster file system: the rule's 60 minutes are for a local disk; twice as long on a retry.
  convert:
    runtime: "240 * attempt"

# The many short jobs go to SLURM in bundles: one SLURM job runs up to N jobs of a group (the
# tiles of a split's feature tables, the feature-subset tables, the demo's scene generation and
# conversion) instead of N seconds-long jobs each waiting in the queue. A group job asks for the
# sum of its members' threads and memory, capped by --cores (they run in waves that fit); its
# time limit is the sum over the waves.
groups:
  synthetic_scene: prepare
  convert: prepare
  features: tiles
  subset: tables
group-components:
  prepare: 8
  tiles: 20
  tables: 20
