#!/usr/bin/env bash
# Fuzzes the library's parsers with libFuzzer (clang, ASan + UBSan): configures build-fuzz/ with
# -DWMLOCO_FUZZ=ON, runs every target (or the ones named) for RUNS executions from its committed
# corpus (tests/fuzz/corpus/<target>), merges the inputs that add coverage back into that corpus,
# and prints one line per target: executions, coverage, corpus size, findings. A finding (crash,
# leak, sanitizer report, timeout) is kept as build-fuzz/findings/<target>/crash-* and makes the
# script fail. CTest replays the committed corpora on every build (fuzz.<target>.corpus).
#
#   scripts/fuzz.sh [RUNS=1000000] [target ...]     targets: json settings weights state mjcf
#                                                    motion terrain (default: all)
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-1000000}
shift || true
targets=("$@")
if (( ${#targets[@]} == 0 )); then
  targets=()
  for f in tests/fuzz/*_fuzz.cpp; do t=$(basename "$f" _fuzz.cpp); targets+=("$t"); done
fi
command -v clang++ > /dev/null || { echo "fuzz.sh: needs clang (apt-get install clang)"; exit 1; }

cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DWMLOCO_FUZZ=ON -DWMLOCO_BUILD_TESTS=ON -DWMLOCO_BUILD_EXAMPLES=OFF > /dev/null
cmake --build build-fuzz --parallel 2 --target "${targets[@]/#/wmloco_fuzz_}" > /dev/null

status=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
for t in "${targets[@]}"; do
  corpus=tests/fuzz/corpus/$t scratch=build-fuzz/scratch/$t findings=build-fuzz/findings/$t
  rm -rf "$scratch" && mkdir -p "$scratch" "$findings"
  cp "$corpus"/* "$scratch"/
  log=build-fuzz/$t.log
  start=$(date +%s)
  if ! build-fuzz/tests/wmloco_fuzz_"$t" -runs="$runs" -max_len=8192 -timeout=10 \
       -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$findings/" "$scratch" \
       > "$log" 2>&1; then
    status=1
  fi
  seconds=$(( $(date +%s) - start ))
  build-fuzz/tests/wmloco_fuzz_"$t" -merge=1 "$corpus" "$scratch" > /dev/null 2>&1 || true
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  found=$(find "$findings" -type f | wc -l)
  echo "$t: ${execs:-0} executions in ${seconds} s, coverage ${cov:-?} edges," \
       "corpus $(ls "$corpus" | wc -l) inputs, findings $found"
  (( found == 0 )) || { status=1; ls "$findings"; tail -30 "$log"; }
done
exit $status
