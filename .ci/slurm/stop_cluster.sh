#!/usr/bin/env bash
# Stop the cluster that start_cluster.sh started from STATE_DIR (default $PCSS_SLURM_DIR or
# /tmp/pcss-slurm): cancel its jobs, then stop slurmd, slurmctld and munged by the PIDs in their
# pid files (TERM, then KILL after 15 s). Never by name. Safe to run twice or when nothing runs.
#   bash .ci/slurm/stop_cluster.sh [STATE_DIR] [--purge]    # --purge also removes STATE_DIR
set -uo pipefail

STATE=${1:-${PCSS_SLURM_DIR:-/tmp/pcss-slurm}}
PURGE=${2:-}
[ -d "$STATE" ] || { echo "stop_cluster: nothing in $STATE"; exit 0; }
STATE=$(cd "$STATE" && pwd)
export PATH="/usr/sbin:/sbin:$PATH"
export SLURM_CONF="$STATE/slurm.conf"   # the copy; /etc/slurm/slurm.conf may be gone

alive() { [ -n "$1" ] && kill -0 "$1" 2>/dev/null; }
pid_of() { [ -f "$1" ] && tr -dc '0-9' < "$1"; }

# Jobs first, so no slurmstepd outlives its slurmd.
if [ -f "$SLURM_CONF" ] && alive "$(pid_of "$STATE/slurmctld.pid")"; then
  jobs=$(timeout 10 squeue -h -o %i 2>/dev/null | tr '\n' ' ')
  if [ -n "${jobs// /}" ]; then
    echo "stop_cluster: cancelling jobs $jobs"
    timeout 10 scancel $jobs 2>/dev/null || true
    for _ in $(seq 20); do
      [ -z "$(timeout 5 squeue -h -t R,CG -o %i 2>/dev/null)" ] && break; sleep 0.5
    done
  fi
fi

status=0
for name in slurmd slurmctld munged; do
  pid=$(pid_of "$STATE/$name.pid")
  if ! alive "$pid"; then rm -f "$STATE/$name.pid"; continue; fi
  kill -TERM "$pid" 2>/dev/null
  for _ in $(seq 30); do alive "$pid" || break; sleep 0.5; done
  if alive "$pid"; then
    echo "stop_cluster: $name (pid $pid) ignored TERM for 15 s; sending KILL"
    kill -KILL "$pid" 2>/dev/null; sleep 0.5
  fi
  if alive "$pid"; then echo "stop_cluster: $name (pid $pid) is still running" >&2; status=1
  else echo "stop_cluster: stopped $name (pid $pid)"; rm -f "$STATE/$name.pid"; fi
done
# Our slurm.conf and gres.conf at the default paths go too (start_cluster.sh marks it with its STATE_DIR).
for conf in /etc/slurm/slurm.conf /etc/slurm/gres.conf; do
  if [ $status = 0 ] && [ -f "$conf" ] && grep -qxF "# pcss-ci-cluster: written by .ci/slurm/start_cluster.sh for $STATE" "$conf"; then
    rm -f "$conf"
  fi
done
[ "$PURGE" = --purge ] && [ $status = 0 ] && rm -rf "$STATE"
exit $status
