#!/bin/bash
# One batch of robot trials as a SLURM job array, and its merge.
#
# As an array task (`sbatch --array=0-15 batch.sbatch`) it runs its shard of the batch into
# $RUNS/shard-ID: `--shard slurm` reads the shard from the array's environment, and `--jobs`
# defaults to --cpus-per-task. `--resume` makes a task safe to run again: a finished shard
# returns at once, an interrupted one runs only its missing trials.
# Outside an array (the dependent job `submit.sh` queues) it merges the shards into
# $RUNS/all: trials.jsonl and summary.json, the bytes one machine would have written.
#
# Submit both with `examples/slurm/submit.sh batch` from the repository's root. The variables
# below may be set in the environment that submits it (sbatch passes it on).
#SBATCH --job-name=cpt-batch
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
set -euo pipefail
CPT_ARENA=${CPT_ARENA:-cpt-arena}
RUNS=${RUNS:-runs/batch}
ARENA=${ARENA:-arenas/robot-open.toml}
CONTROLLER=${CONTROLLER:-gp}
TRIALS=${TRIALS:-10000}
SEED=${SEED:-1}
MODEL=${MODEL:-}   # the GP model file (default: the shipped robots/moth-gp.json)

if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  exec "$CPT_ARENA" batch --arena "$ARENA" --controller "$CONTROLLER" --trials "$TRIALS" \
    --seed "$SEED" ${MODEL:+--model "$MODEL"} --shard slurm --resume \
    --out "$RUNS/shard-$SLURM_ARRAY_TASK_ID"
else
  exec "$CPT_ARENA" merge "$RUNS"/shard-* --out "$RUNS/all"
fi
