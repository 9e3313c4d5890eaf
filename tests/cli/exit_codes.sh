#!/usr/bin/env bash
# The shark binary's contract with scripts and CI: exit code 0 pass, 1
# criteria failed (or rules violated), 2 bad input or error; --help on every
# verb; files where the user asked for them.
# usage: exit_codes.sh SHARK_BINARY SOURCE_DIR
set -u
shark=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
. "$(dirname "$0")/expect.sh"
gt="--set autonomy.localization.mode=ground_truth --no-plots"

expect 0 "run passes" -- "$shark" run "$src/scenarios/fsac_test_field.yaml" $gt --out "$tmp/pass"
for f in report.json telemetry.csv resolved.yaml track.json; do
  [ -s "$tmp/pass/$f" ] || { echo "FAIL: run wrote no $f"; fails=$((fails + 1)); }
done
expect 0 "resolved.yaml runs again as is" -- "$shark" run "$tmp/pass/resolved.yaml" --no-plots --out "$tmp/again"
cmp -s <(grep -v '"wall_time_s"\|"realtime_factor"\|"wall_time_by_part_s"' "$tmp/pass/report.json") \
  <(grep -v '"wall_time_s"\|"realtime_factor"\|"wall_time_by_part_s"' "$tmp/again/report.json") ||
  { echo "FAIL: the resolved scenario gave another report"; fails=$((fails + 1)); }
expect 1 "criteria failed (RES stop)" -- "$shark" run "$src/scenarios/res_stop_test_field.yaml" $gt --out "$tmp/fail"
expect 2 "unknown key in the scenario" -- "$shark" run "$src/tests/data/scenarios/unknown_key.yaml" --out "$tmp/x"
expect 2 "bad --set" -- "$shark" run "$src/scenarios/fsac_test_field.yaml" --set vehicle.mass_kg=-1 --out "$tmp/x"
expect 2 "missing scenario file" -- "$shark" run "$tmp/nope.yaml"
expect 0 "track check passes" -- "$shark" track check stock:autocross_a
expect 1 "track check finds violations" -- "$shark" track check stock:test_field
expect 2 "track check of a broken file" -- "$shark" track check "$src/tests/data/tracks/bad_role.yaml"
expect 0 "track generate" -- "$shark" track generate --seed 3 --out "$tmp/g.yaml"
expect 0 "generated track passes the check" -- "$shark" track check "$tmp/g.yaml"
expect 0 "track convert" -- "$shark" track convert "$tmp/g.yaml" "$tmp/g.csv"
expect 0 "converted track passes the check" -- "$shark" track check "$tmp/g.csv"
expect 0 "compare" -- "$shark" compare "$tmp/pass" "$tmp/fail" --out "$tmp/cmp"
expect 2 "compare of a folder without a report" -- "$shark" compare "$tmp" --out "$tmp/cmp2"
expect 0 "dataset colour in this process" -- "$shark" dataset colour --tracks 2 --samples-per-track 5 --scan-every 3 --jobs 1 --out "$tmp/d1"
expect 0 "dataset colour in 2 worker processes" -- "$shark" dataset colour --tracks 2 --samples-per-track 5 --scan-every 3 --jobs 2 --out "$tmp/d2"
cmp -s "$tmp/d1/colour.bin" "$tmp/d2/colour.bin" || { echo "FAIL: dataset colour --jobs 2 gave other bytes than --jobs 1"; fails=$((fails + 1)); }
expect 2 "dataset colour --jobs 0" -- "$shark" dataset colour --tracks 2 --jobs 0 --out "$tmp/d3"
expect 0 "dataset camera, visible-pixel boxes" -- "$shark" dataset camera --tracks 1 --frames-per-track 1 --boxes visible --out "$tmp/c1"
grep -q '"label_boxes": "visible"' "$tmp/c1/manifest.json" || { echo "FAIL: dataset camera --boxes visible not in the manifest"; fails=$((fails + 1)); }
expect 2 "dataset camera, an unknown box rule" -- "$shark" dataset camera --tracks 1 --frames-per-track 1 --boxes mesh --out "$tmp/c2"
grep -q "must be 'whole', 'visible' or 'amodal', got 'mesh'" "$tmp/out" || { echo "FAIL: --boxes mesh: no clear error"; fails=$((fails + 1)); }
expect 2 "train detector, an unknown slot rule" -- "$shark" train detector "$tmp/c1" --out "$tmp/m.pt" --slots mine
grep -q "slots must be shared, smallest or own, got mine" "$tmp/out" || { echo "FAIL: --slots mine: no clear error"; fails=$((fails + 1)); }
expect 2 "train detector, zoomed crops past 1" -- "$shark" train detector "$tmp/c1" --out "$tmp/m.pt" --zoom-crops 1.5
grep -q "zoom-crops must be in \[0, 1\], got 1.5" "$tmp/out" || { echo "FAIL: --zoom-crops 1.5: no clear error"; fails=$((fails + 1)); }
expect 2 "eval detector, a fusion overlap past 1" -- "$shark" eval detector "$src/autonomy/models/cone_detector.pt" --tracks 1 --flip-tta --tta-fuse-iou 2
grep -q "tta_fuse_iou must be in (0, 1\]" "$tmp/out" || { echo "FAIL: --tta-fuse-iou 2: no clear error"; fails=$((fails + 1)); }
for verb in "run" "compare" "track" "track generate" "track check" "track render" "track convert"; do
  expect 0 "shark $verb --help" -- "$shark" $verb --help
done
expect 2 "unknown verb" -- "$shark" fly
[ "$fails" -eq 0 ] && echo "all CLI checks passed" || echo "$fails CLI checks failed"
exit $((fails > 0))
