#!/usr/bin/env bash
# Builds the test suite under AddressSanitizer + UBSan (Debug, -O1) and runs its unit tests.
# Not part of CI: the sanitized build takes about as long as the Release build and the tests
# together (twice that on a slower machine), so it is run by hand before a release and its
# results are recorded in docs/reliability.md.
# Usage: scripts/sanitize.sh [module ...]   (default: every tests/<module>; e.g. core nn ppo)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --tests
jobs=$(nproc)
modules=("$@")
if ((${#modules[@]} == 0)); then
  for dir in tests/*/; do
    module=$(basename "$dir")
    compgen -G "$dir*_test.cpp" > /dev/null && modules+=("$module")
  done
fi
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" \
  -DWMLOCO_SANITIZE=ON -DWMLOCO_BUILD_EXAMPLES=OFF
cmake --build build-asan -j "$jobs" --target "${modules[@]/#/wmloco_tests_}"
regex=$(IFS='|'; echo "^(${modules[*]})\\.")
ctest --test-dir build-asan --output-on-failure -j "$jobs" -R "$regex"
