#!/bin/bash
# A sweep of displacement scales as a SLURM job array, and its merge.
#
# As an array task (`sbatch --array=0-15 sweep.sbatch`) it runs its shard of every point's
# trials into $RUNS/shard-ID (`--shard slurm`, from the array's environment; `--jobs` from
# --cpus-per-task). A sweep always resumes its points, so a task can be run again: a finished
# shard returns at once.
# Outside an array (the dependent job `submit.sh` queues) the same flags with `--merge` merge
# the shards point by point into $RUNS/all and write sweep.csv, sweep.svg and best.json,
# the bytes one machine's sweep writes (but for best.json's `dir`, the directory it names).
#
# Submit both with `examples/slurm/submit.sh sweep` from the repository's root. The variables
# below may be set in the environment that submits it (sbatch passes it on).
#SBATCH --job-name=cpt-sweep
#SBATCH --cpus-per-task=4
#SBATCH --time=04:00:00
set -euo pipefail
CPT_ARENA=${CPT_ARENA:-cpt-arena}
RUNS=${RUNS:-runs/sweep}
ARENA=${ARENA:-arenas/robot-open.toml}
CONTROLLER=${CONTROLLER:-gp}
SCALES=${SCALES:-10,20,30,40}
TRIALS=${TRIALS:-1000}
SEED=${SEED:-1}
MODEL=${MODEL:-}   # the GP model file (default: the shipped robots/moth-gp.json)

args=(sweep --arena "$ARENA" --controller "$CONTROLLER" --scale "$SCALES" --trials "$TRIALS"
  --seed "$SEED" ${MODEL:+--model "$MODEL"})
if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  exec "$CPT_ARENA" "${args[@]}" --shard slurm --out "$RUNS/shard-$SLURM_ARRAY_TASK_ID"
else
  exec "$CPT_ARENA" "${args[@]}" --merge "$RUNS"/shard-* --out "$RUNS/all"
fi
