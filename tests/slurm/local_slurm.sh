#!/usr/bin/env bash
# A private one-node Slurm for the `slurm` test tier: munge, slurmctld and slurmd on this host, everything (config,
# key socket, state, spool, logs, pids) under STATE_DIR, on free ports, so it disturbs no system Slurm and two
# instances can run side by side. Needs root and the Debian packages slurmctld slurmd slurm-client munge.
# Keep STATE_DIR short (mktemp -d /tmp/slurm.XXXXXX): slurmd and munged put Unix sockets in it, and a socket path
# has at most 107 characters (a longer one makes every job launch fail).
#
#   local_slurm.sh start STATE_DIR   starts the daemons, waits until the node is idle; prints SLURM_CONF=...
#   local_slurm.sh stop STATE_DIR    stops them by the pids recorded in STATE_DIR/pids (TERM, then KILL)
#
# Clients find the instance through SLURM_CONF=STATE_DIR/slurm.conf. The settings are those known to work as
# root in a container on Debian 12's slurm-wlm 22.05 (cgroup plugins fail there; NodeName must be hostname -s).
set -euo pipefail

die() { echo "local_slurm: $*" >&2; exit 1; }

cmd=${1:-}; dir=${2:-}
[ -n "$cmd" ] && [ -n "$dir" ] || die "usage: local_slurm.sh start|stop STATE_DIR"

stop() {
  [ -f "$dir/pids" ] || return 0
  # slurmd first (it owns the job steps), then the controller, then munge.
  local pids=() p
  while read -r name p; do pids+=("$p"); done < <(tac "$dir/pids")
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for _ in $(seq 50); do
    local alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ $alive = 0 ] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  rm -f "$dir/pids"
}

if [ "$cmd" = stop ]; then stop; exit 0; fi
[ "$cmd" = start ] || die "unknown command '$cmd' (start or stop)"

[ "$(id -u)" = 0 ] || die "must run as root (slurmd runs jobs as their user; the tests submit as root)"
for b in /usr/sbin/munged /usr/sbin/slurmctld /usr/sbin/slurmd /usr/bin/sbatch /usr/bin/squeue /usr/bin/scontrol \
         /usr/bin/sinfo /usr/bin/scancel; do
  [ -x "$b" ] || die "$b is missing: apt-get install slurmctld slurmd slurm-client munge (.ci/run does)"
done
id munge >/dev/null 2>&1 || die "no user 'munge' (apt-get install munge)"

mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
[ ${#dir} -le 60 ] || die "STATE_DIR $dir is too long for the Unix sockets in it (at most 60 characters)"
chmod 0755 "$dir"  # munged runs as the munge user and must reach its socket directory
mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
chown munge:munge "$dir/munge"
chmod 0755 "$dir/munge"  # clients need execute permission to reach the socket

# The munge key: the package's, or a fresh one for this instance (owned by munge, mode 0400).
key="$dir/munge/munge.key"
if [ -r /etc/munge/munge.key ]; then install -o munge -g munge -m 0400 /etc/munge/munge.key "$key"
else runuser -u munge -- /usr/sbin/mungekey --create --keyfile="$key"; fi

# Two free TCP ports (slurmctld, slurmd), starting from a pseudo-random one.
port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
ports=(); p=$((20000 + RANDOM % 20000))
while [ ${#ports[@]} -lt 2 ]; do port_free $p && ports+=($p); p=$((p + 1)); done

host=$(hostname -s)
cat > "$dir/slurm.conf" <<CONF
# Written by tests/slurm/local_slurm.sh: a one-node test cluster.
ClusterName=spreadsimtest
SlurmctldHost=$host
SlurmctldPort=${ports[0]}
SlurmdPort=${ports[1]}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
# Quick turnarounds for tests: schedule often, forget finished jobs after 5 minutes.
SchedulerParameters=sched_interval=1
MinJobAge=300
KillWait=5
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$dir/slurm.conf"

: > "$dir/pids"
runuser -u munge -- /usr/sbin/munged --socket="$dir/munge/munge.socket" --key-file="$key" \
  --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" --seed-file="$dir/munge/munged.seed" \
  || die "munged did not start: $(tail -n 3 "$dir/munge/munged.log" 2>/dev/null)"
echo "munged $(cat "$dir/munge/munged.pid")" >> "$dir/pids"
/usr/sbin/slurmctld -i || die "slurmctld did not start: $(tail -n 5 "$dir/log/slurmctld.log" 2>/dev/null)"
for _ in $(seq 100); do [ -s "$dir/slurmctld.pid" ] && break; sleep 0.1; done
echo "slurmctld $(cat "$dir/slurmctld.pid")" >> "$dir/pids"
/usr/sbin/slurmd || { stop; die "slurmd did not start: $(tail -n 5 "$dir/log/slurmd.log" 2>/dev/null)"; }
for _ in $(seq 100); do [ -s "$dir/slurmd.pid" ] && break; sleep 0.1; done
echo "slurmd $(cat "$dir/slurmd.pid")" >> "$dir/pids"

# The node reports in within seconds; wait up to 60 s for it to be idle.
for _ in $(seq 300); do
  state=$(sinfo --noheader --format=%t 2>/dev/null || true)
  [ "$state" = idle ] && { echo "SLURM_CONF=$SLURM_CONF"; exit 0; }
  sleep 0.2
done
log=$(tail -n 5 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" 2>/dev/null || true)
stop
die "the node did not become idle within 60 s (state '${state:-?}'); logs:
$log"
