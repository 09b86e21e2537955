#!/usr/bin/env bash
# Installs the dependencies, builds wmloco (Release, checks enabled) and runs the test suite,
# then every module's unit tests again under ASan + UBSan (scripts/sanitize.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --tests
jobs=$(scripts/jobs.sh)  # compile jobs capped by memory; the tests run on every core
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DWMLOCO_BUILD_TESTS=ON
cmake --build build -j "$jobs"
ctest --test-dir build --output-on-failure -j "$(nproc)"
scripts/sanitize.sh
