#!/usr/bin/env bash
# Runs the agent and train tests (Release with -g) under valgrind's memcheck, leaks included, and
# fails on any error. The [learning] test is left out: its 80 iterations run the code of the
# resume tests for another 12 minutes under valgrind (run alone, in docs/reliability.md). By
# hand, like scripts/sanitize.sh; its results are in docs/reliability.md.
# Usage: scripts/memcheck.sh [module ...]   (default: agent train)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --tests
jobs=${JOBS:-$(nproc)}  # JOBS=1 beside other work
command -v valgrind > /dev/null ||
  { echo "memcheck.sh: needs valgrind (apt-get install valgrind)"; exit 1; }
modules=("$@")
((${#modules[@]} > 0)) || modules=(agent train)
cmake -S . -B build-memcheck -DCMAKE_BUILD_TYPE=RelWithDebInfo -DWMLOCO_BUILD_TESTS=ON \
  -DWMLOCO_BUILD_EXAMPLES=OFF
cmake --build build-memcheck -j "$jobs" --target "${modules[@]/#/wmloco_tests_}"
for module in "${modules[@]}"; do
  valgrind --tool=memcheck --error-exitcode=1 --leak-check=full \
    --suppressions=scripts/memcheck.supp \
    build-memcheck/tests/wmloco_tests_"$module" "~[learning]" --durations yes
done
