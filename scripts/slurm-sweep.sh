#!/usr/bin/env bash
# Run a trilimb sweep as a Slurm job array, then merge the shards.
#
# Usage (on the cluster's login node, with `trilimb` built or on PATH):
#
#   scripts/slurm-sweep.sh SCENARIO SHARDS OUTDIR [sweep options...]
#
#   e.g. scripts/slurm-sweep.sh exp2 64 runs/exp2-x0 --param muscles.A.x0=2.0:3.0:41
#
# It submits two jobs: an array of SHARDS tasks, task K running
# `trilimb sweep SCENARIO --shard K/SHARDS --out OUTDIR/shard-K.json`, and a
# merge job that starts only once every task has succeeded
# (--dependency=afterok) and writes OUTDIR/merged.json. Each shard is a
# deterministic slice, so a failed task can simply be resubmitted
# (sbatch --array=K ...). Set TRILIMB to the binary's path, and pass
# resources with SBATCH_* environment variables or edit the #SBATCH lines
# below (they apply to the array tasks).
#
#SBATCH --job-name=trilimb-sweep
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=%x-%A_%a.out
set -euo pipefail

TRILIMB=${TRILIMB:-trilimb}

if [[ -n "${SLURM_ARRAY_TASK_ID:-}" ]]; then
    # Inside one array task: run its shard.
    scenario=$1 shards=$2 outdir=$3
    shift 3
    export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
    exec "$TRILIMB" sweep "$scenario" --shard "${SLURM_ARRAY_TASK_ID}/${shards}" \
        --out "${outdir}/shard-${SLURM_ARRAY_TASK_ID}.json" "$@"
fi

if [[ $# -lt 3 ]]; then
    sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
fi
scenario=$1 shards=$2 outdir=$3
if ! [[ "$shards" =~ ^[1-9][0-9]*$ ]]; then
    echo "error: SHARDS must be a positive whole number, got '$shards'" >&2
    exit 2
fi
command -v sbatch >/dev/null || { echo "error: sbatch not found: run this on a Slurm login node" >&2; exit 2; }
mkdir -p "$outdir"

array_id=$(sbatch --parsable --array="1-${shards}" "$0" "$@")
shard_files=()
for k in $(seq 1 "$shards"); do
    shard_files+=("${outdir}/shard-${k}.json")
done
merge_id=$(sbatch --parsable --job-name=trilimb-merge --dependency="afterok:${array_id}" \
    --cpus-per-task=1 --time=00:10:00 --output="${outdir}/merge-%j.out" \
    --wrap="$(printf '%q ' "$TRILIMB" merge "${shard_files[@]}" --out "${outdir}/merged.json")")
echo "submitted array ${array_id} (${shards} shards) and merge ${merge_id}: ${outdir}/merged.json"
