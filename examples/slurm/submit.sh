#!/bin/bash
# Queues one experiment on SLURM: a job array of SHARDS tasks (each one shard), and the merge
# as a job that runs only when every task has succeeded (--dependency=afterok). Prints the two
# job ids. Run it from the repository's root (the jobs start where they are submitted):
#
#   examples/slurm/submit.sh batch      # or: sweep, tunnel
#   examples/slurm/submit.sh sweep --cpus-per-task=8 --partition=long
#
# Options after the kind go to both sbatch calls, before the .sbatch file's own #SBATCH lines.
# The environment sets the experiment (every variable the .sbatch file reads: RUNS, TRIALS,
# SEED, CPT_ARENA, ...) and SHARDS (default 16). The tasks' logs go to $RUNS/logs/. When a
# task fails or is cancelled, the merge is cancelled with it: see resubmit.sh.
set -euo pipefail
kind=${1:?usage: submit.sh batch|sweep|tunnel [SBATCH OPTION...]}
shift
here=$(cd "$(dirname "$0")" && pwd)
script="$here/$kind.sbatch"
[ -f "$script" ] || { echo "submit.sh: no $script (batch, sweep or tunnel)" >&2; exit 2; }
SHARDS=${SHARDS:-16}
case $kind in
  batch) RUNS=${RUNS:-runs/batch} ;;
  sweep) RUNS=${RUNS:-runs/sweep} ;;
  tunnel) RUNS=${RUNS:-runs/tunnel} ;;
esac
export RUNS
mkdir -p "$RUNS/logs"

array=$(sbatch --parsable --array="0-$((SHARDS - 1))" \
  --output="$RUNS/logs/%x-%A_%a.out" "$@" "$script")
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes \
  --output="$RUNS/logs/%x-merge-%j.out" "$@" "$script")
merge=${merge%%;*}
echo "array $array ($SHARDS tasks) -> $RUNS/shard-*; merge $merge (after every task) -> $RUNS"
