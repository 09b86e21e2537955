#!/usr/bin/env bash
# The data-parallel benchmark's configurations: at N 64 and 256, 1 rank × 1 thread, 1 × 2 and
# 2 × 1 (JSON lines; BENCHMARKS.md). Needs a build with -DWMLOCO_BUILD_BENCHMARKS=ON and MPI.
#   benchmarks/dist/run.sh [BUILD_DIR=build] [N ...]
set -euo pipefail
build=${1:-build}
shift || true
sizes=("$@")
((${#sizes[@]})) || sizes=(64 256)
bench=$build/benchmarks/wmloco_bench_dist_data_parallel
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
for n in "${sizes[@]}"; do
  iterations=$((n <= 64 ? 2 : 1))  # timed iterations after the warm-up one (N 256: ~40 s each)
  "$bench" "$n" 1 "$iterations"
  OMP_NUM_THREADS=2 "$bench" "$n" 2 "$iterations"
  mpirun -np 2 --oversubscribe --bind-to none "$bench" "$n" 1 "$iterations"
done
