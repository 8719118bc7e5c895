# Local defaults, picked up automatically as the workflow profile.
cores: all
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
latency-wait: 5
default-resources:
  mem_mb: 2000
