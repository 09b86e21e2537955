#!/usr/bin/env bash
# Builds unit tests under AddressSanitizer + UBSan (Debug, -O1) and runs them.
# Usage: scripts/sanitize.sh [module ...]   (default: every tests/<module>; e.g. core nn ppo)
# CI (scripts/test.sh) runs it over every module. No -g: with it the sanitized build
# of one test file takes 2.4 times as long (reports still name the functions).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --tests
jobs=$(scripts/jobs.sh)
modules=("$@")
if ((${#modules[@]} == 0)); then
  for dir in tests/*/; do
    module=$(basename "$dir")
    compgen -G "$dir*_test.cpp" > /dev/null && modules+=("$module")
  done
fi
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1" \
  -DWMLOCO_SANITIZE=address -DWMLOCO_BUILD_EXAMPLES=OFF
cmake --build build-asan -j "$jobs" --target "${modules[@]/#/wmloco_tests_}"
regex=$(IFS='|'; echo "^(${modules[*]})\\.")
ctest --test-dir build-asan --output-on-failure -j "$(nproc)" -L unit -R "$regex"
