#!/usr/bin/env bash
# Builds the tests under ThreadSanitizer (clang, Debug, -O1) and runs their test cases tagged
# [threads], the ones that run on 2+ threads: core (the thread pool), sim (the reference simulator
# on 2 threads against 1), env (the task step on 2 threads against 1) and train (the runner, whose
# GEMMs run on 2 OpenMP threads). Fails on any report. By hand, like scripts/sanitize.sh; its
# results are recorded in docs/reliability.md.
# Usage: scripts/tsan.sh [module ...]   (default: core sim env train)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --tests
jobs=${JOBS:-$(nproc)}  # JOBS=1 beside other work
command -v clang++ > /dev/null ||
  { echo "tsan.sh: needs clang (apt-get install clang libclang-rt-14-dev libomp-dev)"; exit 1; }
modules=("$@")
((${#modules[@]} > 0)) || modules=(core sim env train)
cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" \
  -DCMAKE_CXX_COMPILER=clang++ -DWMLOCO_SANITIZE=thread -DWMLOCO_BUILD_EXAMPLES=OFF
cmake --build build-tsan -j "$jobs" --target "${modules[@]/#/wmloco_tests_}"
# LLVM's OpenMP runtime loads its Archer tool from here when the program runs under TSan; Archer
# tells TSan about OpenMP's barriers, which TSan cannot see in the uninstrumented runtime
export LD_LIBRARY_PATH=$(dirname "$(readlink -f "$(command -v clang++)")")/../lib
export OMP_NUM_THREADS=2 TSAN_OPTIONS="halt_on_error=1 suppressions=$PWD/scripts/tsan.supp"
for module in "${modules[@]}"; do
  build-tsan/tests/wmloco_tests_"$module" "[threads]" --durations yes
done
