#!/bin/bash
# One shard of a keyhole run per task of a Slurm job array: task K of --array=1-N
# runs `keyhole run SCENE --shard K/N` into SHARDS/shard-K. Sent by keyhole-submit.sh,
# which also sends the merge; by hand:
#   sbatch --array=1-N%T --output=SHARDS/logs/shard-%a.out keyhole-array.sbatch \
#     KEYHOLE SCENE SHARDS N [keyhole run options...]
#SBATCH --job-name=keyhole-shard
#SBATCH --ntasks=1
set -eu
if [ $# -lt 4 ]; then
  echo "usage: keyhole-array.sbatch KEYHOLE SCENE SHARDS N [keyhole run options...]" >&2
  exit 2
fi
keyhole="$1" scene="$2" shards="$3" n="$4"
shift 4
k="${SLURM_ARRAY_TASK_ID:?not a job array task: submit with sbatch --array=1-N}"
# the trials of the shard run on the task's CPUs; the outputs do not depend on it
threads="${SLURM_CPUS_PER_TASK:-1}"
exec "$keyhole" run "$scene" --shard "$k/$n" --threads "$threads" --out "$shards/shard-$k" "$@"
