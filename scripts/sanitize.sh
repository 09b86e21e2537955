#!/usr/bin/env bash
# Builds unit tests under AddressSanitizer + UBSan (Debug, -O1) and runs them.
# Usage: scripts/sanitize.sh [module ...]   (e.g. core nn ppo; default: every test executable,
# the fuzz corpora's replays included). CI (scripts/test.sh) runs the default. No -g: with it
# the sanitized build of one test file takes 2.4 times as long (reports still name functions).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --tests
jobs=$(scripts/jobs.sh)
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1" \
  -DWMLOCO_SANITIZE=address -DWMLOCO_BUILD_EXAMPLES=OFF
if (($# == 0)); then
  # every test executable (the fuzz corpora's replays too) in one build: make would build
  # several --target goals one after another, each on the cores only its own files can use
  cmake --build build-asan -j "$jobs"
  ctest --test-dir build-asan --output-on-failure -j "$(nproc)" -L 'unit|fuzz'
else
  cmake --build build-asan -j "$jobs" --target "${@/#/wmloco_tests_}"
  regex=$(IFS='|'; echo "^($*)\\.")
  ctest --test-dir build-asan --output-on-failure -j "$(nproc)" -L unit -R "$regex"
fi
