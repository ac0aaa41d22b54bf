#!/bin/bash
# The paper's simulation experiment (`tunnel`) as a SLURM job array, and its merge.
#
# As an array task (`sbatch --array=0-15 tunnel.sbatch`) it runs its shard of every cell's
# trials into $RUNS/shard-ID (`--shard slurm`, from the array's environment; `--jobs` from
# --cpus-per-task). The tunnel always resumes its cells, so a task can be run again: a
# finished shard returns at once.
# Outside an array (the dependent job `submit.sh` queues) the same flags with `--merge` merge
# the shards cell by cell into $RUNS/all and write table.csv, summary.json and tunnel.svg.
#
# Submit both with `examples/slurm/submit.sh tunnel` from the repository's root. The
# variables below may be set in the environment that submits it (sbatch passes it on).
#SBATCH --job-name=cpt-tunnel
#SBATCH --cpus-per-task=4
#SBATCH --time=04:00:00
set -euo pipefail
CPT_ARENA=${CPT_ARENA:-cpt-arena}
RUNS=${RUNS:-runs/tunnel}
TUNNEL_ENV=${TUNNEL_ENV:-both}
TRIALS=${TRIALS:-1000}
SEED=${SEED:-0}
MODEL=${MODEL:-}   # the GP model file (default: the shipped robots/moth-gp.json)

args=(tunnel --env "$TUNNEL_ENV" --trials "$TRIALS" --seed "$SEED" ${MODEL:+--model "$MODEL"})
if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  exec "$CPT_ARENA" "${args[@]}" --shard slurm --out "$RUNS/shard-$SLURM_ARRAY_TASK_ID"
else
  exec "$CPT_ARENA" "${args[@]}" --merge "$RUNS"/shard-* --out "$RUNS/all"
fi
