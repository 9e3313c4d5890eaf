#!/usr/bin/env bash
# Submits slurm-shards.sbatch as an array of N tasks and a merge job that runs
# after all of them (afterany: a failed task shows up as a missing shard).
# usage: slurm-submit.sh -n SHARDS --out OUT [--shark PATH] -- batch SCENARIO --tracks SET ...
#        slurm-submit.sh -n SHARDS --out OUT [--shark PATH] -- tune TUNING.yaml
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
shark="$here/../../build/bin/shark"
shards=""
out=""
while [ $# -gt 0 ]; do
  case "$1" in
    -n) shards=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --shark) shark=$2; shift 2 ;;
    --) shift; break ;;
    *) echo "slurm-submit.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
[ -n "$shards" ] && [ -n "$out" ] && [ $# -ge 2 ] || { sed -n '2,6p' "$0" >&2; exit 2; }
command -v sbatch >/dev/null || { echo "slurm-submit.sh: sbatch not found (a Slurm cluster is needed)" >&2; exit 2; }
mkdir -p "$out"
out=$(realpath "$out")
shark=$(realpath "$shark")
verb=$1
export SHARK="$shark" SHARK_OUT="$out" SHARK_ARGS="$*"
array=$(sbatch --parsable --array=1-"$shards" --export=ALL "$here/slurm-shards.sbatch")
dirs=""
for i in $(seq 1 "$shards"); do dirs="$dirs $out/shard-$i"; done
finish="$shark merge $dirs --out $out/merged"
[ "$verb" = tune ] && finish="$finish && $shark tune $2 --resume --out $out/merged"
merge=$(sbatch --parsable --dependency=afterany:"$array" --job-name=shark-merge \
  --output="$out/merge.log" --wrap "$finish")
echo "submitted array $array ($shards shards) and merge $merge; results in $out/merged"
