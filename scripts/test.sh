#!/usr/bin/env bash
# Installs the dependencies, builds wmloco (Release, checks enabled) and runs the test suite;
# with CI=true it also runs the fast tests under AddressSanitizer + UBSan.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
jobs=$(nproc)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$jobs"
ctest --test-dir build --output-on-failure -j "$jobs"
if [[ "${CI:-}" == "true" || "${WMLOCO_SANITIZE:-}" == "1" ]]; then
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DWMLOCO_SANITIZE=ON \
    -DWMLOCO_BUILD_EXAMPLES=OFF
  cmake --build build-asan -j "$jobs"
  ctest --test-dir build-asan --output-on-failure -j "$jobs" -L unit
fi
