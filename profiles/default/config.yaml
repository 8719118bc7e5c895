# Local defaults, picked up automatically as the workflow profile. Snakemake applies it after
# --profile too, so it must not set what the SLURM profile sets (latency-wait, default-resources).
cores: all
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
