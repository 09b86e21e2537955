#!/usr/bin/env bash
# Installs the dependencies, builds wmloco (Release, checks enabled) and runs the test suite;
# with CI=true it also runs the fast tests under AddressSanitizer + UBSan.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --tests
jobs=$(nproc)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$jobs"
ctest --test-dir build --output-on-failure -j "$jobs"
if [[ "${CI:-}" == "true" || "${WMLOCO_SANITIZE:-}" == "1" ]]; then
  # the fast unit tests of the modules with the most pointer arithmetic, under ASan + UBSan
  asan_modules=(core autodiff nn ppo rewards terrain sensors)
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" \
    -DWMLOCO_SANITIZE=ON -DWMLOCO_BUILD_EXAMPLES=OFF
  cmake --build build-asan -j "$jobs" --target "${asan_modules[@]/#/wmloco_tests_}"
  regex=$(IFS='|'; echo "^(${asan_modules[*]})\\.")
  ctest --test-dir build-asan --output-on-failure -j "$jobs" -R "$regex"
fi
