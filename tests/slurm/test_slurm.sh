#!/usr/bin/env bash
# A real single-node Slurm on localhost (scripts/slurm/local-cluster.sh: Debian's slurm-wlm
# and munge): keyhole-submit.sh without a cluster first, then a 4-shard job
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
export KEYHOLE_SLURM_DIR="$WORK/cluster-state"
CLUSTER="$SRC/scripts/slurm/local-cluster.sh"
cleanup() {
  "$CLUSTER" down >/dev/null 2>&1
  rm -rf "$WORK"
}
trap cleanup EXIT
trap 'exit 1' INT TERM
fail=0
check() {
  local name="$1"; shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fail=1; fi
}
die() { echo "FAIL $1"; for f in "$KEYHOLE_SLURM_DIR"/*.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }

cat >"$WORK/tiny.yaml" <<'YAML'
name: tiny
time: {duration: 0.1}
trials:
  - {name: tip, delta_T: [0.002, 0, 0]}
YAML
# no cluster: one line saying so and how to start the local one, nothing written
msg=$(SLURM_CONF="$WORK/no-such.conf" "$SRC/scripts/slurm/keyhole-submit.sh" -k "$KEYHOLE" "$WORK/tiny.yaml" \
  "$WORK/nocluster" 2>&1)
rc=$?
check "without a cluster: exit 1" test "$rc" -eq 1
check "without a cluster: one line naming local-cluster.sh" \
  test "$(printf '%s\n' "$msg" | wc -l)" -eq 1 -a -n "$(printf '%s' "$msg" | grep 'local-cluster.sh up')"
check "without a cluster: nothing written" test ! -e "$WORK/nocluster" -a ! -e "$WORK/nocluster.shards"

# the single-node Slurm users start with scripts/slurm/local-cluster.sh
"$CLUSTER" status >/dev/null 2>&1 && die "local-cluster.sh status says up before up"
up_out=$("$CLUSTER" up 2>&1) || { echo "$up_out"; die "local-cluster.sh up"; }
conf=$(printf '%s\n' "$up_out" | sed -n 's/^export SLURM_CONF=//p')
check "local-cluster.sh up prints the SLURM_CONF line" test -f "$conf"
export SLURM_CONF="$conf"
check "local-cluster.sh status: up" "$CLUSTER" status
again=$("$CLUSTER" up 2>&1)
check "local-cluster.sh up twice: up already" test -n "$(printf '%s' "$again" | grep 'up already')"
for d in munged slurmctld slurmd; do
  check "$d recorded by its PID" test "$(ps -o comm= -p "$(cat "$KEYHOLE_SLURM_DIR/$d.pid")")" = "$d"
done
echo "ok   single-node Slurm up ($(printf '%s\n' "$up_out" | head -n 1))"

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
if [ "$fail" -ne 0 ]; then for f in "$WORK"/cluster.shards/logs/*.out "$KEYHOLE_SLURM_DIR"/slurm*.log; do echo "== $f"; tail -15 "$f"; done; fi
pids=$(cat "$KEYHOLE_SLURM_DIR"/munged.pid "$KEYHOLE_SLURM_DIR"/slurmctld.pid "$KEYHOLE_SLURM_DIR"/slurmd.pid)
"$CLUSTER" down >/dev/null
gone=1
for p in $pids; do kill -0 "$p" 2>/dev/null && gone=0; done
check "local-cluster.sh down: the daemons stopped, its folder removed" test "$gone" -eq 1 -a ! -e "$KEYHOLE_SLURM_DIR"
exit $fail
