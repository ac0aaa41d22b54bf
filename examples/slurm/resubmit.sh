#!/bin/bash
# After a task of an array failed, was cancelled or timed out (its merge is then cancelled
# too): runs the merge here, which either finishes (every shard was done after all) or names
# every shard that is unfinished, torn or missing and writes nothing of it; then queues the
# array again with the same environment, and a new dependent merge. Every task runs with
# --resume (a sweep and the tunnel always resume): the finished shards return at once, the
# others run only their missing trials, so the merged result is the same bytes as an
# uninterrupted run.
#
#   examples/slurm/resubmit.sh batch      # or: sweep, tunnel
#
# Give the same variables (RUNS, TRIALS, SHARDS, ...) and sbatch options as to submit.sh. The whole array is
# queued again, not only the failed tasks: a task's shard is its place in the array
# (SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT), which a smaller array would change.
set -euo pipefail
kind=${1:?usage: resubmit.sh batch|sweep|tunnel [SBATCH OPTION...]}
here=$(cd "$(dirname "$0")" && pwd)
script="$here/$kind.sbatch"
[ -f "$script" ] || { echo "resubmit.sh: no $script (batch, sweep or tunnel)" >&2; exit 2; }
case $kind in
  batch) RUNS=${RUNS:-runs/batch} ;;
  sweep) RUNS=${RUNS:-runs/sweep} ;;
  tunnel) RUNS=${RUNS:-runs/tunnel} ;;
esac
export RUNS
# The .sbatch file outside an array is the merge.
if env -u SLURM_ARRAY_TASK_ID bash "$script"; then
  echo "every shard was finished: merged in $RUNS"
  exit 0
fi
echo "resubmit.sh: queueing the array again (the finished shards return at once)" >&2
exec "$here/submit.sh" "$@"
