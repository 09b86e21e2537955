#!/usr/bin/env bash
# Prints how many compile jobs this machine can run at once: one per 4 GiB of MemAvailable (the
# largest translation unit, examples/train.cpp, peaks at 3.9 GB RSS under g++ 12 -O3), at least
# 1, at most nproc. Without /proc/meminfo (not Linux): nproc.
set -euo pipefail
cores=$(nproc)
available_kib=$(awk '/^MemAvailable:/ {print $2}' /proc/meminfo 2>/dev/null || true)
if [[ -z "$available_kib" ]]; then
  echo "$cores"
  exit 0
fi
jobs=$((available_kib / (4 * 1024 * 1024)))
((jobs < 1)) && jobs=1
((jobs > cores)) && jobs=$cores
echo "$jobs"
