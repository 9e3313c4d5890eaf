#!/usr/bin/env bash
# README command 2 (and what CI runs): install the dependencies, build with
# warnings as errors, and run the whole test suite with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh -DSHARK_WERROR=ON
jobs=$(nproc 2>/dev/null || echo 2)
cd build
ctest --output-on-failure -j"$jobs" --timeout 900
