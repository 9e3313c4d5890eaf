#!/usr/bin/env bash
# Runs a `shark batch` or a `shark tune` (random/grid search) as N shards with
# GNU Parallel — on this machine or over several hosts (--sshlogin) — then
# merges them into OUT/merged (a tuning is finished there with --resume: the
# held-out runs and best.yaml).
#
# usage: parallel-shards.sh -n SHARDS --out OUT [-S SSHLOGIN]... [--shark PATH] [--jobs J]
#                           -- batch SCENARIO --tracks SET [batch options]
#                           -- tune TUNING.yaml
#
#   -n SHARDS     number of shards (work units are dealt round-robin: unit k -> shard k mod N)
#   -S SSHLOGIN   GNU Parallel's --sshlogin, repeatable: ':' is this machine,
#                 '4/user@host' runs up to 4 shards on host. Remote hosts need the
#                 same shark build and OUT at the same path (a shared file system).
#   --jobs J      worker processes per shard (default 1: a shard is one core's work)
#   --shark PATH  the shark binary (default build/bin/shark next to this script's repo)
#
# Every shard is deterministic and keyed by its index: a lost shard is rerun
# alone (`parallel-shards.sh ... ` again skips nothing, but the rerun gives
# the same bytes), and `shark merge` refuses a missing or foreign shard.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
shark="$here/../../build/bin/shark"
shards=""
out=""
jobs=1
logins=()
while [ $# -gt 0 ]; do
  case "$1" in
    -n) shards=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -S|--sshlogin) logins+=(--sshlogin "$2"); shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --shark) shark=$2; shift 2 ;;
    --) shift; break ;;
    *) echo "parallel-shards.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
if [ -z "$shards" ] || [ -z "$out" ] || [ $# -lt 2 ]; then
  sed -n '2,25p' "$0" >&2
  exit 2
fi
verb=$1
shift
case "$verb" in batch|tune) ;; *) echo "parallel-shards.sh: verb must be batch or tune" >&2; exit 2 ;; esac
command -v parallel >/dev/null || { echo "parallel-shards.sh: GNU parallel not installed (apt install parallel)" >&2; exit 2; }
[ ${#logins[@]} -eq 0 ] && logins=(--sshlogin :)
shark=$(realpath "$shark")
mkdir -p "$out"
out=$(realpath "$out")
# Exit code 1 of a shard means "some run did not pass" — a result, not a failure of the shard.
parallel --will-cite --halt never --workdir "$PWD" "${logins[@]}" \
  "$shark" "$verb" "$@" --shard {}/"$shards" --jobs "$jobs" --no-plots --out "$out/shard-{}" \
  '>' "$out/shard-{}.log" '2>&1' ';' 'c=$?; [ $c -le 1 ] || { echo "shard {} failed (exit $c)"; exit $c; }' \
  ::: $(seq 1 "$shards")
dirs=()
for i in $(seq 1 "$shards"); do dirs+=("$out/shard-$i"); done
set +e
"$shark" merge "${dirs[@]}" --out "$out/merged"
rc=$?
set -e
if [ "$verb" = tune ] && [ $rc -eq 0 ]; then
  "$shark" tune "$1" --resume --jobs "$jobs" --out "$out/merged"
  rc=$?
fi
echo "merged: $out/merged"
exit $rc
