#!/usr/bin/env bash
# A real single-node Slurm cluster on this machine, for the Slurm executor's tests
# (tests/slurm.rs) and for trying `mdrl sweep --executor slurm` without a cluster.
#
#   bash scripts/slurm_local.sh start DIR   installs slurm-wlm and munge (Debian) if missing,
#                                           writes DIR/slurm.conf and starts munged, slurmctld
#                                           and slurmd as root, with state and spool in DIR
#   bash scripts/slurm_local.sh stop DIR    stops the three daemons by the PIDs in DIR
#
# Clients find the cluster through SLURM_CONF=DIR/slurm.conf (the start prints the line to
# export). One node, `localhost`, with this machine's CPUs and memory, in one partition
# `debug`. Requeued jobs may run again at once (no requeue hold), and a job has
# KillWait = 30 s between its SIGTERM and SIGKILL: the time a run has to checkpoint.
#
# Exit status 3 means Slurm cannot be installed or started here; the tests are then skipped,
# with a line that says so.
set -euo pipefail

action=${1:-}
dir=${2:-}
if [ -z "$action" ] || [ -z "$dir" ]; then
  echo "usage: bash scripts/slurm_local.sh start|stop DIR" >&2
  exit 2
fi

# Stops the three daemons and waits (up to 10 s each) until they have exited, so that their
# folders can be removed after this returns.
stop_daemons() {
  for daemon in slurmd slurmctld munged; do
    if [ -f "$dir/$daemon.pid" ]; then
      pid=$(cat "$dir/$daemon.pid")
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 1 100); do
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.1
      done
      rm -f "$dir/$daemon.pid"
    fi
  done
}

case "$action" in
  stop)
    stop_daemons
    exit 0
    ;;
  start) ;;
  *)
    echo "slurm_local.sh: unknown action $action (start or stop)" >&2
    exit 2
    ;;
esac

if [ "$(id -u)" != 0 ]; then
  echo "slurm_local.sh: the daemons are started as root (SlurmUser=root); run as root" >&2
  exit 3
fi
if ! command -v slurmctld > /dev/null || ! command -v munged > /dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  if ! { apt-get install -y -q slurm-wlm munge > /dev/null 2>&1 ||
         { apt-get update -q > /dev/null 2>&1 &&
           apt-get install -y -q slurm-wlm munge > /dev/null 2>&1; }; }; then
    echo "slurm_local.sh: slurm-wlm and munge cannot be installed here" >&2
    exit 3
  fi
fi

dir=$(mkdir -p "$dir" && cd "$dir" && pwd)
mkdir -p "$dir/state" "$dir/spool" "$dir/munge" "$dir/log"
chmod 700 "$dir/munge"

# munge: its own key, socket and PID file in DIR, so nothing system-wide is touched.
key="$dir/munge/munge.key"
[ -f "$key" ] || dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
chmod 400 "$key"
socket="$dir/munge/munge.socket"
munged --force --key-file="$key" --socket="$socket" --pid-file="$dir/munged.pid" \
  --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munge.seed"

cpus=$(nproc)
memory_mb=$(( $(awk '/MemTotal/ { print $2 }' /proc/meminfo) / 1024 - 1024 ))
cat > "$dir/slurm.conf" <<EOF
ClusterName=mdrl-local
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
ReturnToService=2
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldPort=$(( 16817 + RANDOM % 2000 ))
SlurmdPort=$(( 18817 + RANDOM % 2000 ))
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
KillWait=30
MinJobAge=600
InactiveLimit=0
Waittime=0
SchedulerParameters=nohold_on_prolog_fail
NodeName=localhost CPUs=$cpus RealMemory=$memory_mb State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

export SLURM_CONF="$dir/slurm.conf"
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"

# Ready when the node takes jobs.
for _ in $(seq 1 60); do
  if sinfo -h -o %t 2> /dev/null | grep -qE '^(idle|mix|alloc)'; then
    echo "export SLURM_CONF=$SLURM_CONF"
    exit 0
  fi
  sleep 0.5
done
echo "slurm_local.sh: the node did not come up; see $dir/log/" >&2
sinfo >&2 || true
stop_daemons
exit 3
