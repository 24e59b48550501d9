#!/bin/bash
# Sends a keyhole run to Slurm: a job array of N shards (keyhole-array.sbatch, at most
# THROTTLE at once), then `keyhole merge` as a job that starts once every shard has
# succeeded (--dependency=afterok). The shards go to OUT.shards/shard-K and Slurm's
# logs to OUT.shards/logs/, beside them: never inside a keyhole output folder.
#   keyhole-submit.sh [-n N] [-t THROTTLE] [-c CPUS] [-k KEYHOLE] SCENE OUT [keyhole run options...]
# Prints the two job ids (array, merge).
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
n=8 throttle=0 cpus=1 keyhole="$(command -v keyhole || true)"
usage() {
  echo "usage: keyhole-submit.sh [-n N] [-t THROTTLE] [-c CPUS] [-k KEYHOLE] SCENE OUT [keyhole run options...]" >&2
  exit 2
}
while getopts "n:t:c:k:h" o; do
  case "$o" in
    n) n="$OPTARG" ;;
    t) throttle="$OPTARG" ;;
    c) cpus="$OPTARG" ;;
    k) keyhole="$OPTARG" ;;
    *) usage ;;
  esac
done
shift $((OPTIND - 1))
[ $# -ge 2 ] || usage
case "$n$throttle$cpus" in *[!0-9]*) echo "keyhole-submit.sh: -n, -t and -c take whole numbers" >&2; exit 2 ;; esac
[ "$n" -ge 1 ] || usage
[ -n "$keyhole" ] && [ -x "$keyhole" ] || { echo "keyhole-submit.sh: no keyhole binary (give -k KEYHOLE)" >&2; exit 2; }
scene="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
out="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"
shift 2
keyhole="$(cd "$(dirname "$keyhole")" && pwd)/$(basename "$keyhole")"
# the scene and options are checked here, before anything is queued
"$keyhole" validate "$scene" "$@" >/dev/null
# a cluster to queue on, before anything is written (without a slurm.conf, sinfo
# looks for a configless cluster in DNS for a minute: five seconds of that here)
conf="${SLURM_CONF:-/etc/slurm/slurm.conf}"
wait_s=20
[ -f "$conf" ] || wait_s=5
if ! command -v sbatch >/dev/null 2>&1 || ! timeout "$wait_s" sinfo -h >/dev/null 2>&1; then
  echo "keyhole-submit.sh: no Slurm cluster is reachable (sinfo failed); a single-node one on this machine:" \
    "sudo $here/local-cluster.sh up, then the export SLURM_CONF=... line it prints" >&2
  exit 1
fi
shards="$out.shards"
mkdir -p "$shards/logs"
array="1-$n"
[ "$throttle" -gt 0 ] && array="$array%$throttle"
array_id=$(sbatch --parsable --array="$array" --cpus-per-task="$cpus" \
  --output="$shards/logs/shard-%a.out" "$here/keyhole-array.sbatch" "$keyhole" "$scene" "$shards" "$n" "$@")
array_id="${array_id%%;*}"
dirs=""
for k in $(seq 1 "$n"); do dirs="$dirs '$shards/shard-$k'"; done
merge_id=$(sbatch --parsable --job-name=keyhole-merge --dependency="afterok:$array_id" \
  --output="$shards/logs/merge.out" --wrap="exec '$keyhole' merge '$out'$dirs")
merge_id="${merge_id%%;*}"
echo "$array_id $merge_id"
