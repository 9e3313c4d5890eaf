#!/usr/bin/env bash
# A Slurm job array running one shard of a `shark batch` (or a random/grid
# `shark tune`) per array task; submit with slurm-submit.sh, which also queues
# the merge. Each task reads:
#   SHARK        the shark binary (on a file system every node sees)
#   SHARK_OUT    the output folder (shared); task i writes $SHARK_OUT/shard-i
#   SHARK_ARGS   the verb and its arguments, e.g. "batch scenarios/fsac_test_field.yaml --tracks gen:1-100"
# and Slurm's SLURM_ARRAY_TASK_ID (1..N, the shard) and SLURM_ARRAY_TASK_COUNT (N).
#SBATCH --job-name=shark-shard
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --output=shark-shard-%A_%a.log
set -euo pipefail
for v in SHARK SHARK_OUT SHARK_ARGS SLURM_ARRAY_TASK_ID SLURM_ARRAY_TASK_COUNT; do
  [ -n "${!v:-}" ] || { echo "slurm-shards.sbatch: $v is not set (run as a Slurm array task)" >&2; exit 2; }
done
# shellcheck disable=SC2086  # SHARK_ARGS is a word list on purpose
set +e
"$SHARK" $SHARK_ARGS --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --no-plots --out "$SHARK_OUT/shard-$SLURM_ARRAY_TASK_ID"
rc=$?
set -e
# 1 = some run did not pass: a result the merge reports, not a failed task.
[ $rc -le 1 ] || exit $rc
