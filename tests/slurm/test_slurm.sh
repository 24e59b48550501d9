#!/usr/bin/env bash
# A real single-node Slurm on localhost (Debian's slurm-wlm and munge): a 4-shard job
# array of a small sweep through scripts/slurm/keyhole-submit.sh, its merge job, and
# the merged outputs compared byte for byte with a local run. The daemons run in the
# background from a folder of their own and are stopped by their PIDs on every exit.
set -u
KEYHOLE="$1"
SRC="$2"
for b in munged mungekey slurmctld slurmd sbatch squeue sinfo; do
  command -v "$b" >/dev/null 2>&1 || [ -x "/usr/sbin/$b" ] || { echo "SKIP: $b not installed (scripts/install-deps.sh)"; exit 77; }
done
PATH="$PATH:/usr/sbin"
WORK="$(mktemp -d /tmp/keyhole-slurm.XXXXXX)"
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null
  done
  rm -rf "$WORK"
}
trap cleanup EXIT
trap 'exit 1' INT TERM
fail=0
check() {
  local name="$1"; shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fail=1; fi
}
die() { echo "FAIL $1"; for f in "$WORK"/*.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }

# munge: its own key, socket and files
mkdir -p "$WORK/munge" && chmod 700 "$WORK/munge"
mungekey -c -k "$WORK/munge/munge.key" >/dev/null 2>&1 || dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 2>/dev/null
chmod 400 "$WORK/munge/munge.key"
munged -F --force --key-file="$WORK/munge/munge.key" --socket="$WORK/munge/munge.socket" \
  --pid-file="$WORK/munge/munged.pid" --log-file="$WORK/munged.log" --seed-file="$WORK/munge/seed" \
  >>"$WORK/munged.log" 2>&1 &
pids+=($!)

# a port pair free on this machine
port=$(python3 -c 'import socket
for p in range(20000, 30000, 2):
    ok = True
    for q in (p, p + 1):
        s = socket.socket()
        try: s.bind(("127.0.0.1", q))
        except OSError: ok = False
        s.close()
    if ok: print(p); break')
host=$(hostname -s)
cpus=$(nproc)
mkdir -p "$WORK/state" "$WORK/spool"
cat >"$WORK/slurm.conf" <<CONF
ClusterName=keyhole-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=$(id -un)
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$WORK/munge/munge.socket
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
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$WORK/slurm.conf"
for _ in $(seq 50); do [ -S "$WORK/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$WORK/munge/munge.socket" ] || die "munged did not start"
slurmctld -D -i -f "$SLURM_CONF" >>"$WORK/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >>"$WORK/slurmd.log" 2>&1 &
pids+=($!)
up=0
for _ in $(seq 60); do
  if sinfo -h -o '%t' 2>/dev/null | grep -Eq '^(idle|mix|alloc)'; then up=1; break; fi
  sleep 0.5
done
[ "$up" -eq 1 ] || die "the node did not come up"
echo "ok   single-node Slurm up ($host, ports $port-$((port + 1)))"

# a small sweep: 2 variants x 2 trials, on the jacobian plant
cat >"$WORK/sweep.yaml" <<'YAML'
name: slurm_sweep
seed: 2
time: {duration: 0.3, dt: 0.002}
trials:
  - {name: tip, delta_T: [0.002, 0, 0], controller: {type: tip}}
  - {name: adaptive, delta_T: [0, 0, 0.002], controller: {type: adaptive}}
sweep:
  grid: {controller.kp: [60, 120]}
YAML
"$KEYHOLE" run "$WORK/sweep.yaml" --out "$WORK/local" >/dev/null
check "local run" test -f "$WORK/local/sweep.csv"
ids=$("$SRC/scripts/slurm/keyhole-submit.sh" -n 4 -t 2 -k "$KEYHOLE" "$WORK/sweep.yaml" "$WORK/cluster")
check "submitted an array and a merge" test "$(echo "$ids" | wc -w)" -eq 2
merge_id=${ids##* }
done_ok=0
for _ in $(seq 240); do
  if [ -z "$(squeue -h 2>/dev/null)" ]; then done_ok=1; break; fi
  sleep 0.5
done
[ "$done_ok" -eq 1 ] || die "the jobs did not finish within 120 s"
check "merge job wrote the outputs" test -f "$WORK/cluster/run.json"
check "merged outputs = the local run, byte for byte" diff -r -x run.json "$WORK/local" "$WORK/cluster"
check "four shards" test "$(ls -d "$WORK"/cluster.shards/shard-* | wc -l)" -eq 4
check "Slurm's logs beside the shards" test -f "$WORK/cluster.shards/logs/shard-1.out" -a -f "$WORK/cluster.shards/logs/merge.out"
check "no log inside an output folder" test -z "$(find "$WORK/cluster" "$WORK"/cluster.shards/shard-* -name '*.out')"
if [ "$fail" -ne 0 ]; then for f in "$WORK"/cluster.shards/logs/*.out "$WORK"/slurm*.log; do echo "== $f"; tail -15 "$f"; done; fi
exit $fail
