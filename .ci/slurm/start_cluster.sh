#!/usr/bin/env bash
# Start a real single-node SLURM cluster on localhost, for CI (.ci/slurm/run.sh) or to try the
# SLURM profile by hand (docs/cluster.md):
#
#   bash .ci/slurm/start_cluster.sh [STATE_DIR]     # default $PCSS_SLURM_DIR or /tmp/pcss-slurm
#   source STATE_DIR/env.sh                         # SLURM_CONF, PCSS_SLURM_PARTITION, ...
#   ... sinfo, sbatch, snakemake --profile profiles/slurm ...
#   bash .ci/slurm/stop_cluster.sh [STATE_DIR]
#
# Installs Debian's slurmctld, slurmd, slurm-client and munge when missing (root and apt-get
# needed; nothing is installed when they are present). slurm.conf and gres.conf go to Debian's
# default folder /etc/slurm (an existing file that this script did not write stops it;
# stop_cluster.sh removes ours). Everything else lives in STATE_DIR: a copy of slurm.conf, the munge socket,
# spool and state folders, logs, pid files. No service manager is used; the daemons are started
# here and stopped by stop_cluster.sh by the PIDs in their pid files. No accounting database:
# job status comes from squeue (MinJobAge keeps finished jobs visible for 10 minutes) and every
# finished job is recorded in STATE_DIR/jobcomp.log (jobcomp/filetxt: JobId, JobName, JobState,
# Partition, ...).
#
# Partitions: "pcss" (what PCSS_SLURM_PARTITION names in env.sh) and "fallback" (the default
# partition), so a job that lands in "pcss" proves that the profile's partition reached sbatch;
# "gpu" (PCSS_SLURM_GPU_PARTITION) with one pretend GPU (gres.conf, device file /dev/null).
#
# Every wait has a timeout. Exit status 0 when the node is idle and a test job ran.
set -euo pipefail

STATE=${1:-${PCSS_SLURM_DIR:-/tmp/pcss-slurm}}
PORT=${PCSS_SLURM_PORT:-6817}          # slurmctld; slurmd listens on PORT+1
WAIT_S=${PCSS_SLURM_WAIT_S:-60}
say() { echo "start_cluster: $*"; }
die() { echo "start_cluster: ERROR: $*" >&2; exit 1; }

# -- packages ------------------------------------------------------------------------------------
need=()
for pair in slurmctld:slurmctld slurmd:slurmd sbatch:slurm-client munged:munge; do
  command -v "${pair%%:*}" >/dev/null 2>&1 || [ -x "/usr/sbin/${pair%%:*}" ] || need+=("${pair#*:}")
done
if [ ${#need[@]} -gt 0 ]; then
  [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null || \
    die "missing ${need[*]}; install them: sudo apt-get install ${need[*]}"
  say "installing Debian packages: ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt_opts=(-y -qq -o Dpkg::Options::=--force-confdef -o Dpkg::Options::=--force-confold
            -o DPkg::Lock::Timeout=120 --no-install-recommends)
  # Without policy-rc.d a package's postinst may try to start its daemon; we start them ourselves.
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d; chmod +x /usr/sbin/policy-rc.d
    trap 'rm -f /usr/sbin/policy-rc.d' EXIT
  fi
  timeout 600 apt-get install "${apt_opts[@]}" "${need[@]}" >/dev/null 2>&1 || {
    timeout 300 apt-get update -qq >/dev/null
    timeout 600 apt-get install "${apt_opts[@]}" "${need[@]}" >/dev/null; }
  rm -f /usr/sbin/policy-rc.d; trap - EXIT
fi
export PATH="/usr/sbin:/sbin:$PATH"

# -- state folder --------------------------------------------------------------------------------
if [ -f "$STATE/slurmctld.pid" ] && kill -0 "$(cat "$STATE/slurmctld.pid")" 2>/dev/null; then
  die "a cluster from $STATE is running (pid $(cat "$STATE/slurmctld.pid")); stop it: bash $(dirname "$0")/stop_cluster.sh $STATE"
fi
for p in "$PORT" "$((PORT + 1))"; do
  if ss -Hltn "sport = :$p" 2>/dev/null | grep -q .; then
    die "port $p is in use (another SLURM?); set PCSS_SLURM_PORT to a free pair of ports"
  fi
done
mkdir -p "$STATE"
STATE=$(cd "$STATE" && pwd)
chmod 0755 "$STATE"   # munged (user munge) must reach its socket and log below
rm -rf "$STATE/munge" "$STATE/spool" "$STATE"/*.log "$STATE"/*.pid
mkdir -p "$STATE/munge" "$STATE/spool/ctld" "$STATE/spool/d"

# -- munge: our own socket in STATE, run as the munge user (Debian's package makes the key) -------
KEY=/etc/munge/munge.key
if [ ! -s "$KEY" ]; then
  say "creating $KEY"
  install -d -o munge -g munge -m 0700 /etc/munge
  (umask 077; dd if=/dev/urandom of="$KEY" bs=1 count=1024 status=none)
fi
chown munge:munge "$KEY"; chmod 0400 "$KEY"
chown munge:munge "$STATE/munge"; chmod 0755 "$STATE/munge"   # munged: socket dir must be a+x
SOCK="$STATE/munge/munge.socket"
runuser -u munge -- munged --socket="$SOCK" --pid-file="$STATE/munge/munged.pid" \
  --log-file="$STATE/munge/munged.log" --seed-file="$STATE/munge/munged.seed" --key-file="$KEY" \
  || die "munged did not start: $(tail -5 "$STATE/munge/munged.log" 2>/dev/null)"
for _ in $(seq 50); do [ -S "$SOCK" ] && break; sleep 0.2; done
[ -S "$SOCK" ] || die "munged made no socket in 10 s: $(tail -5 "$STATE/munge/munged.log" 2>/dev/null)"
cp "$STATE/munge/munged.pid" "$STATE/munged.pid"
munge -n --socket="$SOCK" | unmunge --socket="$SOCK" >/dev/null || die "munge/unmunge round trip failed"

# -- slurm.conf ----------------------------------------------------------------------------------
CPUS=$(nproc)
MEM=$(slurmd -C 2>/dev/null | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' | head -1)
[ -n "$MEM" ] || MEM=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 ))
# The configuration must sit at Debian's default path, /etc/slurm/slurm.conf: the executor
# plugin's job step strips SLURM_* variables (SLURM_CONF included) before its inner srun, which
# then finds no configuration anywhere else. A file there that this script did not write stops it.
CONF=/etc/slurm/slurm.conf
MARK="# pcss-ci-cluster: written by .ci/slurm/start_cluster.sh"
if [ -e "$CONF" ]; then
  grep -qF "$MARK" "$CONF" || \
    die "$CONF exists and was not written by this script (a real SLURM installation?); not touching it"
  other=$(sed -n "s|^$MARK for ||p" "$CONF" | head -1)
  if [ -n "$other" ] && [ "$other" != "$STATE" ] && [ -f "$other/slurmctld.pid" ] && \
     kill -0 "$(cat "$other/slurmctld.pid")" 2>/dev/null; then
    die "another cluster of this script runs from $other; stop it first: bash $(dirname "$0")/stop_cluster.sh $other"
  fi
fi
mkdir -p /etc/slurm
cat > "$STATE/slurm.conf" <<EOF
$MARK for $STATE
# A single-node cluster on localhost, no accounting database. Removed by stop_cluster.sh.
ClusterName=pcss-ci
SlurmctldHost=localhost
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCK
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MinJobAge=600
KillWait=5
InactiveLimit=0
Waittime=0
SlurmctldTimeout=30
SlurmdTimeout=60
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$STATE/jobcomp.log
StateSaveLocation=$STATE/spool/ctld
SlurmdSpoolDir=$STATE/spool/d
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/slurmctld.log
SlurmdLogFile=$STATE/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
GresTypes=gpu
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM Gres=gpu:1 State=UNKNOWN
PartitionName=fallback Nodes=localhost Default=YES MaxTime=INFINITE State=UP
PartitionName=pcss Nodes=localhost Default=NO MaxTime=INFINITE State=UP
PartitionName=gpu Nodes=localhost Default=NO MaxTime=INFINITE State=UP
EOF
# One pretend GPU (its device file is /dev/null), so that a rule's gpu=1 becomes a real SLURM GPU
# allocation (sbatch --gpus=1, CUDA_VISIBLE_DEVICES in the job) in the "gpu" partition.
printf '%s for %s\nNodeName=localhost Name=gpu File=/dev/null\n' "$MARK" "$STATE" > "$STATE/gres.conf"
GRES=/etc/slurm/gres.conf
if [ -e "$GRES" ] && ! grep -qF "$MARK" "$GRES"; then die "$GRES exists and was not written by this script; not touching it"; fi
cp "$STATE/gres.conf" "$GRES.tmp.$$" && mv "$GRES.tmp.$$" "$GRES"
cp "$STATE/slurm.conf" "$CONF.tmp.$$" && mv "$CONF.tmp.$$" "$CONF"
cat > "$STATE/env.sh" <<EOF
# source this: the cluster of $STATE
export SLURM_CONF=$CONF
export PATH=/usr/sbin:/sbin:\$PATH
export PCSS_SLURM_PARTITION=pcss
export PCSS_SLURM_GPU_PARTITION=gpu
export PCSS_SLURM_ACCOUNT=
export PCSS_SLURM_DIR=$STATE
EOF
export SLURM_CONF="$CONF"

# -- daemons -------------------------------------------------------------------------------------
slurmctld -f "$SLURM_CONF" || die "slurmctld did not start: $(tail -5 "$STATE/slurmctld.log" 2>/dev/null)"
slurmd -f "$SLURM_CONF" -N localhost || die "slurmd did not start: $(tail -5 "$STATE/slurmd.log" 2>/dev/null)"

state=""
for _ in $(seq $((WAIT_S * 2))); do
  state=$(timeout 10 sinfo -h -N -n localhost -o %t 2>/dev/null | head -1 || true)
  [ "$state" = idle ] && break
  sleep 0.5
done
if [ "$state" != idle ]; then
  echo "--- slurmctld.log" >&2; tail -20 "$STATE/slurmctld.log" >&2 || true
  echo "--- slurmd.log" >&2; tail -20 "$STATE/slurmd.log" >&2 || true
  die "node not idle after ${WAIT_S} s (state '${state:-none}'); logs above; stop with stop_cluster.sh $STATE"
fi

# A first job, end to end (munge credentials, slurmd, slurmstepd), before anything relies on it.
out=$(timeout 60 srun -p pcss -N1 -n1 -t 1 hostname 2>&1) || \
  die "a test job (srun hostname) failed: $out; logs in $STATE"
say "cluster up in $STATE (${CPUS} CPUs, ${MEM} MB, 1 pretend GPU; partitions pcss, gpu, fallback); source $STATE/env.sh"
