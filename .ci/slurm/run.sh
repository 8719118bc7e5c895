#!/usr/bin/env bash
# CI: the demo on a real single-node SLURM cluster through profiles/slurm, checked against a
# local run (.ci/slurm/check_slurm_run.py says what is checked). Starts the cluster
# (start_cluster.sh, installing Debian's slurm and munge packages when missing), runs the checks,
# and always stops the daemons by PID (stop_cluster.sh, on EXIT). Needs root; a few minutes.
#   bash .ci/slurm/run.sh            # exit status 0 when every check passed
# PCSS_SLURM_KEEP=1 keeps the working folder (results, logs) for a look afterwards.
set -euo pipefail
cd "$(dirname "$0")/../.."
t0=$(date +%s)
bash setup.sh

STATE=$(mktemp -d /tmp/pcss-slurm.XXXXXX)
WORK="$STATE/check"
# A free pair of ports for slurmctld / slurmd (another cluster may hold the default 6817).
for port in $(seq 6817 10 6997); do
  ss -Hltn "( sport = :$port or sport = :$((port + 1)) )" 2>/dev/null | grep -q . || break
done
export PCSS_SLURM_PORT=$port

cleanup() {
  rc=$?
  bash .ci/slurm/stop_cluster.sh "$STATE" || rc=1
  if [ "${PCSS_SLURM_KEEP:-0}" = 1 ] || [ $rc != 0 ]; then
    echo "slurm-ci: cluster logs and working folder kept in $STATE"
  else
    rm -rf "$STATE"
  fi
  secs=$(( $(date +%s) - t0 ))
  if [ $rc = 0 ]; then echo "slurm-ci: PASS in ${secs} s (cluster start ${t_start:-?} s, checks ${t_check:-?} s)"
  else echo "slurm-ci: FAIL (exit $rc) after ${secs} s; see the lines above and $STATE"; fi
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

t1=$(date +%s)
timeout -k 10 900 bash .ci/slurm/start_cluster.sh "$STATE"
t_start=$(( $(date +%s) - t1 ))
# shellcheck disable=SC1091
source "$STATE/env.sh"

t1=$(date +%s)
# Five Snakemake runs of at most SLURM_TIMEOUT each (check_slurm_run.py); together about 10 minutes
# here, 14 on a slower CI machine: this bound only stops a hung cluster.
timeout -s INT -k 30 1800 .venv/bin/python .ci/slurm/check_slurm_run.py --work "$WORK"
t_check=$(( $(date +%s) - t1 ))
