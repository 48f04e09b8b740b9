#!/usr/bin/env bash
# End to end on a real Slurm (scripts/local-slurm.sh: one node on this
# machine), run by .ci/run; docs/cluster.md describes what it checks:
#
#  1. Exp 2 as a 4-shard job array with two faults — shard 2 exits non-zero
#     and shard 3 is cancelled with scancel while it runs: the merge job is
#     cancelled, not left pending; `trilimb merge` names shards 2 and 3;
#     rerunning only those (--only 2,3) merges to the bytes of the unsharded
#     `trilimb sweep exp2`.
#  2. Exp 2's basins under extreme co-contraction, 4 shards of the Monte
#     Carlo samples: the merge equals the unsharded `basins --out` file.
#
# Where Slurm cannot be installed or started (not root, no apt-get, no
# registry) it prints why and exits 0 without testing. Needs
# target/release/trilimb (cargo build --release).
set -euo pipefail
cd "$(dirname "$0")/.."
start_s=$SECONDS
BIN=$PWD/target/release/trilimb
[[ -x "$BIN" ]] || { echo "slurm_cluster: $BIN is missing: run cargo build --release" >&2; exit 1; }

skip() {
    echo "== skipping the real-Slurm test: $*"
    exit 0
}
fail_early() {
    echo "slurm_cluster: FAILED: $*" >&2
    bash scripts/local-slurm.sh stop >/dev/null 2>&1 || true
    exit 1
}
[[ "$(id -u)" -eq 0 ]] || skip "it needs root to install and start Slurm"
command -v apt-get >/dev/null || command -v slurmctld >/dev/null || skip "no apt-get to install Slurm"

already=0
bash scripts/local-slurm.sh status >/dev/null 2>&1 && already=1
if ! out=$(bash scripts/local-slurm.sh start 2>&1); then
    skip "scripts/local-slurm.sh start failed: $(echo "$out" | tail -n 1)"
fi
# The clients below run as a user's new shell would: without SLURM_CONF,
# finding the cluster at Slurm's default path (local-slurm.sh links it).
# Only where someone else's slurm.conf holds that path does start print an
# export line instead, and this test uses it, saying so.
unset SLURM_CONF
if export_line=$(echo "$out" | grep '^export SLURM_CONF='); then
    echo "== slurm_cluster: the default slurm.conf is not ours; using: $export_line"
    eval "$export_line"
else
    env -u SLURM_CONF bash -c 'sinfo -h -o %t' | grep -qx idle \
        || fail_early "a new shell without SLURM_CONF does not find the cluster"
    echo "== real Slurm: a new shell without SLURM_CONF finds the cluster; sbatch and slurm-sweep.sh run without it"
fi
work=$(mktemp -d)
cleanup() {
    scancel --user="$(id -un)" >/dev/null 2>&1 || true
    [[ $already -eq 1 ]] || bash scripts/local-slurm.sh stop >/dev/null 2>&1 || true
    rm -rf "$work"
}
trap cleanup EXIT

fail() {
    echo "slurm_cluster: FAILED: $*" >&2
    exit 1
}

# Waits until none of the given jobs is pending or running (60 s at most).
wait_done() {
    local ids
    ids=$(IFS=,; echo "$*")
    for _ in $(seq 600); do
        [[ -z "$(squeue -h -j "$ids" -o %i 2>/dev/null)" ]] && return 0
        sleep 0.1
    done
    squeue
    fail "jobs $ids still queued after 60 s"
}

job_state() { scontrol show job "$1" | grep -o 'JobState=[A-Z_]*' | head -n 1 | cut -d= -f2; }

# Submits with scripts/slurm-sweep.sh; sets $array and $merge.
submit() {
    local ids
    ids=$(bash scripts/slurm-sweep.sh "$@" 2>/dev/null)
    array=$(echo "$ids" | awk '$1 == "array" { print $2 }')
    merge=$(echo "$ids" | awk '$1 == "merge" { print $2 }')
    [[ -n "$array" && -n "$merge" ]] || fail "slurm-sweep.sh printed no job ids: $ids"
}

echo "== real Slurm: Exp 2, 4 shards, shard 2 failing and shard 3 cancelled"
"$BIN" sweep exp2 --out "$work/unsharded.json" 2>/dev/null
cat >"$work/faulty" <<FAULTY
#!/usr/bin/env bash
# trilimb, but shard 2 fails and shard 3 hangs until it is cancelled.
case " \$* " in
    *" --shard 2/4 "*) echo "injected failure" >&2; exit 3 ;;
    *" --shard 3/4 "*) sleep 300 ;;
esac
exec "$BIN" "\$@"
FAULTY
chmod +x "$work/faulty"
TRILIMB=$work/faulty submit exp2 4 "$work/sweep"
for _ in $(seq 600); do
    [[ "$(squeue -h -j "${array}_3" -o %T 2>/dev/null)" == RUNNING ]] && break
    sleep 0.1
done
[[ "$(squeue -h -j "${array}_3" -o %T 2>/dev/null)" == RUNNING ]] || fail "shard 3 never ran"
scancel "${array}_3"
wait_done "$array" "$merge"
[[ "$(job_state "${array}_2")" == FAILED ]] || fail "shard 2 is $(job_state "${array}_2"), not FAILED"
[[ "$(job_state "${array}_3")" == CANCELLED ]] || fail "shard 3 is $(job_state "${array}_3"), not CANCELLED"
[[ "$(job_state "$merge")" == CANCELLED ]] || fail "the merge job is $(job_state "$merge"), not CANCELLED"
[[ ! -e "$work/sweep/merged.json" ]] || fail "a merged file exists after a failed shard"
[[ -e "$work/sweep/shard-1.json" && -e "$work/sweep/shard-4.json" ]] || fail "shards 1 and 4 did not finish"
set +e
msg=$("$BIN" merge "$work"/sweep/shard-*.json --out "$work/partial.json" 2>&1)
code=$?
set -e
[[ $code -eq 2 ]] || fail "merge of shards 1 and 4 exited $code, not 2"
[[ "$msg" == *"shards 2, 3 of 4 missing"* ]] || fail "merge did not name the missing shards: $msg"
echo "   merge job cancelled; merge says: ${msg#error: }"

echo "== real Slurm: rerun shards 2 and 3 only"
TRILIMB=$BIN submit --only 2,3 exp2 4 "$work/sweep"
wait_done "$array" "$merge"
[[ "$(job_state "$merge")" == COMPLETED ]] || fail "the rerun's merge is $(job_state "$merge")"
cmp "$work/sweep/merged.json" "$work/unsharded.json" || fail "the merged sweep differs from the unsharded one"
echo "   merged.json is byte-identical to trilimb sweep exp2"

echo "== real Slurm: Exp 2 basins (extreme), 4 shards of 4000 samples"
basins=(--condition extreme --samples 4000)
"$BIN" basins exp2 "${basins[@]}" --out "$work/basins-unsharded.json" 2>/dev/null
TRILIMB=$BIN submit --basins exp2 4 "$work/basins" "${basins[@]}"
wait_done "$array" "$merge"
[[ "$(job_state "$merge")" == COMPLETED ]] || fail "the basins merge is $(job_state "$merge")"
cmp "$work/basins/merged.json" "$work/basins-unsharded.json" || fail "the merged basins differ from the unsharded estimate"
echo "   merged.json is byte-identical to trilimb basins exp2 --out"

echo "== real Slurm: passed in $((SECONDS - start_s)) s"
