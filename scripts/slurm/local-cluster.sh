#!/usr/bin/env bash
# A single-node Slurm on this machine, for keyhole-submit.sh without a cluster: munge,
# slurmctld and slurmd (Debian's slurm-wlm and munge) from a folder of their own,
# listening on localhost, one partition "local" with this machine's CPUs. The same
# setup tests/slurm/test_slurm.sh runs on. Needs root (slurmd runs jobs as their
# users).
#
#   local-cluster.sh up       start it (or say it is up); prints the line to use it:
#                             export SLURM_CONF=DIR/slurm.conf
#   local-cluster.sh status   whether each daemon runs, and sinfo
#   local-cluster.sh down     stop the daemons by their recorded PIDs, remove DIR
#
# DIR is $KEYHOLE_SLURM_DIR, else ~/.keyhole-slurm.
set -u
dir=${KEYHOLE_SLURM_DIR:-$HOME/.keyhole-slurm}
PATH="$PATH:/usr/sbin"
daemons="munged slurmctld slurmd"
say() { echo "local-cluster.sh: $*"; }
die() { echo "local-cluster.sh: $*" >&2; exit 1; }

pid_of() { [ -f "$dir/$1.pid" ] && cat "$dir/$1.pid"; }
alive() { local p; p=$(pid_of "$1") && [ -n "$p" ] && kill -0 "$p" 2>/dev/null; }

stop_all() {
  local d p
  for d in slurmd slurmctld munged; do
    p=$(pid_of "$d") || continue
    [ -n "$p" ] && kill "$p" 2>/dev/null
  done
  for d in slurmd slurmctld munged; do
    p=$(pid_of "$d") || continue
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null
  done
}

node_up() { SLURM_CONF="$dir/slurm.conf" sinfo -h -o '%t' 2>/dev/null | grep -Eq '^(idle|mix|alloc)'; }

up() {
  if [ -f "$dir/slurm.conf" ] && alive munged && alive slurmctld && alive slurmd; then
    say "up already ($dir)"
    echo "export SLURM_CONF=$dir/slurm.conf"
    return 0
  fi
  [ "$(id -u)" -eq 0 ] || die "needs root: slurmd runs the jobs as their users (sudo $0 up)"
  for b in munged slurmctld slurmd sinfo sbatch; do
    command -v "$b" >/dev/null 2>&1 || die "$b not found: apt-get install slurm-wlm munge"
  done
  stop_all  # what a half-started earlier attempt left
  rm -rf "$dir"
  mkdir -p "$dir/munge" "$dir/state" "$dir/spool" || die "cannot create $dir"
  chmod 700 "$dir/munge"
  mungekey -c -k "$dir/munge/munge.key" >/dev/null 2>&1 ||
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 2>/dev/null
  chmod 400 "$dir/munge/munge.key"
  # the daemons in the foreground of their own sessions, their PIDs recorded here
  setsid munged -F --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/munged.log" --seed-file="$dir/munge/seed" \
    >>"$dir/munged.log" 2>&1 </dev/null &
  echo $! >"$dir/munged.pid"
  local port host cpus
  port=$(python3 -c 'import socket
for p in range(20000, 30000, 2):
    ok = True
    for q in (p, p + 1):
        s = socket.socket()
        try: s.bind(("127.0.0.1", q))
        except OSError: ok = False
        s.close()
    if ok: print(p); break')
  [ -n "$port" ] || { stop_all; die "no free port pair in 20000-30000"; }
  host=$(hostname -s)
  cpus=$(nproc)
  cat >"$dir/slurm.conf" <<CONF
ClusterName=keyhole-local
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=$(id -un)
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.daemon.pid
SlurmdPidFile=$dir/slurmd.daemon.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  for _ in $(seq 50); do [ -S "$dir/munge/munge.socket" ] && break; sleep 0.1; done
  [ -S "$dir/munge/munge.socket" ] || { stop_all; die "munged did not start (see $dir/munged.log)"; }
  setsid slurmctld -D -i -f "$dir/slurm.conf" >>"$dir/slurmctld.log" 2>&1 </dev/null &
  echo $! >"$dir/slurmctld.pid"
  setsid slurmd -D -f "$dir/slurm.conf" >>"$dir/slurmd.log" 2>&1 </dev/null &
  echo $! >"$dir/slurmd.pid"
  for _ in $(seq 60); do
    node_up && break
    sleep 0.5
  done
  node_up || { stop_all; die "the node did not come up within 30 s (see $dir/slurm*.log)"; }
  say "up: node $host, $cpus CPUs, partition local, ports $port-$((port + 1)), in $dir"
  echo "export SLURM_CONF=$dir/slurm.conf"
}

status() {
  local d any=0
  for d in $daemons; do
    if alive "$d"; then say "$d runs (pid $(pid_of "$d"))"; any=1; else say "$d is not running"; fi
  done
  if [ "$any" -eq 1 ] && [ -f "$dir/slurm.conf" ]; then
    SLURM_CONF="$dir/slurm.conf" sinfo 2>&1
    echo "export SLURM_CONF=$dir/slurm.conf"
  fi
  alive munged && alive slurmctld && alive slurmd
}

down() {
  [ -d "$dir" ] || { say "not up (no $dir)"; return 0; }
  stop_all
  rm -rf "$dir"
  say "down ($dir removed)"
}

case "${1:-}" in
  up) up ;;
  down) down ;;
  status) status ;;
  *) echo "usage: local-cluster.sh up|status|down   (state in \$KEYHOLE_SLURM_DIR, else ~/.keyhole-slurm)" >&2; exit 2 ;;
esac
