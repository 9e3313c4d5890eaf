#!/usr/bin/env bash
# Batch runs beyond one process (issue 8): the GNU Parallel recipe on this
# machine (--sshlogin :) and the Slurm array task script (run here with the
# environment a Slurm array gives each task) must merge to the same summary
# as one plain `shark batch`; a sharded grid tuning merged and resumed must
# give the evaluations of one `shark tune`; and the verbs' exit codes.
# usage: cluster_recipes.sh SHARK_BINARY SOURCE_DIR
set -u
shark=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
. "$(dirname "$0")/expect.sh"
same() {  # same DESCRIPTION FILE_A FILE_B
  if cmp -s "$2" "$3"; then
    echo "ok:   $1"
  else
    echo "FAIL: $1: $2 and $3 differ"
    diff "$2" "$3" | head -10
    fails=$((fails + 1))
  fi
}
accel="$src/scenarios/acceleration.yaml"
batch_args=(batch "$accel" --tracks stock:acceleration --seeds 1-3)

expect 0 "plain batch" -- "$shark" "${batch_args[@]}" --jobs 2 --no-plots --out "$tmp/one"
# The plain batch forks its runs from itself; SHARK_BATCH_WORKER starts a new
# shark process per run instead: the same records and the same end states.
expect 0 "the batch with a shark process per run" -- env SHARK_BATCH_WORKER="$shark" \
  "$shark" "${batch_args[@]}" --jobs 2 --no-plots --out "$tmp/spawned"
same "forked runs give the spawned runs' runs.csv" "$tmp/one/runs.csv" "$tmp/spawned/runs.csv"
hashes() { find "$1" -name report.json | sort | xargs grep -h '"state_hash"'; }
hashes "$tmp/one" >"$tmp/h_fork"
hashes "$tmp/spawned" >"$tmp/h_spawn"
[ -s "$tmp/h_fork" ] || { echo "FAIL: no state hashes in the forked batch's reports"; fails=$((fails + 1)); }
same "forked runs end in the spawned runs' states" "$tmp/h_fork" "$tmp/h_spawn"
expect 0 "GNU Parallel recipe, 2 shards on localhost" -- \
  "$src/scripts/cluster/parallel-shards.sh" -n 2 -S 2/: --shark "$shark" --out "$tmp/par" -- \
  "${batch_args[@]}"
same "GNU Parallel shards merge to the plain batch's summary" "$tmp/one/summary.txt" "$tmp/par/merged/summary.txt"
same "GNU Parallel shards merge to the plain batch's runs.csv" "$tmp/one/runs.csv" "$tmp/par/merged/runs.csv"

for i in 1 2; do
  expect 0 "Slurm array task $i/2" -- env SLURM_ARRAY_TASK_ID=$i SLURM_ARRAY_TASK_COUNT=2 \
    SHARK="$shark" SHARK_OUT="$tmp/slurm" SHARK_ARGS="${batch_args[*]}" \
    bash "$src/scripts/cluster/slurm-shards.sbatch"
done
expect 0 "merge of the Slurm shards" -- "$shark" merge "$tmp/slurm/shard-1" "$tmp/slurm/shard-2" --out "$tmp/slurm/merged"
same "Slurm shards merge to the plain batch's summary" "$tmp/one/summary.txt" "$tmp/slurm/merged/summary.txt"
expect 2 "merge with a shard missing" -- "$shark" merge "$tmp/slurm/shard-1" --out "$tmp/x"
expect 2 "Slurm task script outside an array" -- env SHARK="$shark" SHARK_OUT="$tmp/s2" SHARK_ARGS="${batch_args[*]}" \
  bash "$src/scripts/cluster/slurm-shards.sbatch"

tuning="$src/tests/data/tuning/accel_grid.yaml"
expect 0 "plain grid tuning" -- "$shark" tune "$tuning" --jobs 2 --no-plots --out "$tmp/tune"
expect 0 "GNU Parallel recipe, sharded grid tuning" -- \
  "$src/scripts/cluster/parallel-shards.sh" -n 2 --shark "$shark" --out "$tmp/ptune" -- tune "$tuning"
same "sharded tuning gives the plain tuning's evaluations" "$tmp/tune/evaluations.csv" "$tmp/ptune/merged/evaluations.csv"
same "sharded tuning gives the plain tuning's best.yaml" "$tmp/tune/best.yaml" "$tmp/ptune/merged/best.yaml"
expect 2 "tuning an existing folder without --resume" -- "$shark" tune "$tuning" --out "$tmp/tune"

expect 1 "batch with a failing run" -- "$shark" batch "$accel" --tracks stock:acceleration --set time_limit_s=2 --no-plots --out "$tmp/failing"
grep -q "failing runs (1)" "$tmp/failing/summary.txt" || { echo "FAIL: the failing run is not listed"; fails=$((fails + 1)); }
expect 2 "batch without --tracks" -- "$shark" batch "$accel"
expect 2 "batch with a bad track set" -- "$shark" batch "$accel" --tracks gen:9-1
expect 2 "tune of a missing file" -- "$shark" tune "$tmp/nope.yaml"
for verb in batch tune merge; do
  expect 0 "shark $verb --help" -- "$shark" $verb --help
done
[ "$fails" -eq 0 ] && echo "all cluster-recipe checks passed" || echo "$fails cluster-recipe checks failed"
exit $((fails > 0))
