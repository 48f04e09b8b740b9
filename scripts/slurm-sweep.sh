#!/usr/bin/env bash
# Run a trilimb sweep, or a Monte-Carlo basin estimate, as a Slurm job
# array, then merge the shards (docs/cluster.md).
#
# Usage (on the cluster's login node, with `trilimb` built or on PATH):
#
#   scripts/slurm-sweep.sh [--basins] [--only K,L,…] SCENARIO SHARDS OUTDIR [options...]
#
#   e.g. scripts/slurm-sweep.sh exp2 64 runs/exp2-x0 --param muscles.A.x0=2.0:3.0:41
#        scripts/slurm-sweep.sh --basins exp2 100 runs/exp2-basins --condition extreme --samples 100000000
#
# It submits two jobs: an array of SHARDS tasks, task K running
# `trilimb sweep SCENARIO --shard K/SHARDS --out OUTDIR/shard-K.json options`
# (with --basins: `trilimb basins …`), and a merge job that starts once
# every task has succeeded (--dependency=afterok) and writes
# OUTDIR/merged.json. If a task fails or is cancelled, the merge job is
# cancelled too (--kill-on-invalid-dep=yes) instead of waiting forever;
# resubmit only the failed shards with --only K,L (same other arguments)
# and the new merge writes the same bytes as a run without the failure.
# Set TRILIMB to the binary's path; pass resources with SBATCH_*
# environment variables or edit the #SBATCH lines below (they apply to the
# array tasks). Each task's log is OUTDIR/shard-K-jobID.out. It prints
# `array ID` and `merge ID` lines.
#
#SBATCH --job-name=trilimb-shard
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
set -euo pipefail

TRILIMB=${TRILIMB:-trilimb}

if [[ -n "${SLURM_ARRAY_TASK_ID:-}" ]]; then
    # Inside one array task: run its shard.
    command=$1 scenario=$2 shards=$3 outdir=$4
    shift 4
    export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
    exec "$TRILIMB" "$command" "$scenario" --shard "${SLURM_ARRAY_TASK_ID}/${shards}" \
        --out "${outdir}/shard-${SLURM_ARRAY_TASK_ID}.json" "$@"
fi

usage() {
    sed -n '2,23p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

command=sweep only=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --basins) command=basins; shift ;;
        --only) [[ $# -ge 2 ]] || usage; only=$2; shift 2 ;;
        --only=*) only=${1#--only=}; shift ;;
        -h|--help) usage ;;
        *) break ;;
    esac
done
[[ $# -ge 3 ]] || usage
scenario=$1 shards=$2 outdir=$3
shift 3
if ! [[ "$shards" =~ ^[1-9][0-9]*$ ]]; then
    echo "error: SHARDS must be a positive whole number, got '$shards'" >&2
    exit 2
fi
tasks="1-${shards}"
if [[ -n "$only" ]]; then
    if ! [[ "$only" =~ ^[1-9][0-9]*(,[1-9][0-9]*)*$ ]]; then
        echo "error: --only takes shard numbers, e.g. 3,7; got '$only'" >&2
        exit 2
    fi
    for k in ${only//,/ }; do
        if (( k > shards )); then
            echo "error: --only: shard $k is beyond SHARDS = $shards" >&2
            exit 2
        fi
    done
    tasks=$only
fi
command -v sbatch >/dev/null || { echo "error: sbatch not found: run this on a Slurm login node" >&2; exit 2; }
mkdir -p "$outdir"

array_id=$(sbatch --parsable --array="$tasks" --output="${outdir}/shard-%a-job%A.out" "$0" "$command" "$scenario" "$shards" "$outdir" "$@")
array_id=${array_id%%;*}
shard_files=()
for k in $(seq 1 "$shards"); do
    shard_files+=("${outdir}/shard-${k}.json")
done
merge_id=$(sbatch --parsable --job-name=trilimb-merge --dependency="afterok:${array_id}" \
    --kill-on-invalid-dep=yes --cpus-per-task=1 --time=00:10:00 --output="${outdir}/merge-%j.out" \
    --wrap="$(printf '%q ' "$TRILIMB" merge "${shard_files[@]}" --out "${outdir}/merged.json")")
merge_id=${merge_id%%;*}
echo "array ${array_id}"
echo "merge ${merge_id}"
echo "submitted ${command} shards ${tasks} of ${shards} and their merge: ${outdir}/merged.json" >&2
