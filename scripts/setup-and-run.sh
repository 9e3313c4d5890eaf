#!/usr/bin/env bash
# README command 1: install the dependencies (apt, skipped when present),
# build, and run the default scenario: the paper's test field, FSAC mission,
# the whole stack on simulated LiDAR + camera (scenarios/full_stack_test_field.yaml).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
out=runs/default
set +e
build/bin/shark run scenarios/full_stack_test_field.yaml --out "$out"
rc=$?
set -e
echo
echo "report:  $(pwd)/$out/report.json"
echo "plots:   $(pwd)/$out/*.png"
echo "map:     $(pwd)/$out/map.png (the cone grid, as the paper's Fig. 9), $out/map.yaml"
exit $rc
