#!/usr/bin/env bash
# Soak (issue #19): a training run with its resident memory sampled every minute, then the
# growth after warm-up and the wall time per iteration over the run's first and last thirds.
#   scripts/soak.sh [SECONDS=7200] [RUN_DIR=runs/soak] [train options ...]
#   scripts/soak.sh --report RUN_DIR      the summary and charts of a finished soak, again
# Without train options it is the default configuration (WM-LOCO, stairs, 256 envs). Writes
# RUN_DIR/rss.csv (minutes since the start, RSS in MB, from minute 1) beside the run's log.csv and, when
# build/examples/plot_csv is built, their charts RUN_DIR/rss.png and RUN_DIR/iteration_time.png.
# Needs build/examples/train.
set -euo pipefail
cd "$(dirname "$0")/.."
plot=${PLOT_CSV:-build/examples/plot_csv}

report() {
  local dir=$1
  # growth after warm-up: the first sample (one minute in) against the last
  awk -F, 'NR == 2 {first = $2} NR > 1 {last = $2; n++}
    END {if (n < 2) {print "soak: fewer than 2 samples"; exit}
         printf "soak: %d samples, RSS %.1f MB at 1 min, %.1f MB at the end: growth %+.2f %%\n",
                n, first, last, 100 * (last - first) / first}' "$dir/rss.csv"
  awk -F, 'NR == 1 {for (i = 1; i <= NF; i++) col[$i] = i; next}
    {t[NR - 1] = $col["collection_s"] + $col["learning_s"]; n = NR - 1}
    END {a = int(n / 3); s1 = s3 = 0; for (i = 1; i <= a; i++) s1 += t[i];
         for (i = n - a + 1; i <= n; i++) s3 += t[i];
         if (a > 0) printf "soak: %d iterations, %.2f s per iteration in the first third, %.2f in the last\n",
                           n, s1 / a, s3 / a}' "$dir/run/log.csv"
  [[ -x $plot ]] || { echo "soak: no charts ($plot is not built)"; return; }
  "$plot" --csv "$dir/rss.csv" --x minute --y rss_mb --title "RESIDENT MEMORY OF TRAIN" \
    --x-label "WALL TIME (MIN)" --y-label "RSS (MB)" --out "$dir/rss.png"
  "$plot" --csv "$dir/run/log.csv" --x iteration --y collection_s,learning_s --smooth 10 \
    --title "WALL TIME PER ITERATION" --x-label ITERATION --y-label SECONDS \
    --out "$dir/iteration_time.png"
}

if [[ ${1:-} == --report ]]; then
  report "${2:?soak: --report needs a soak directory}"
  exit
fi
seconds=${1:-7200}
dir=${2:-runs/soak}
shift $(($# < 2 ? $# : 2))
bin=${TRAIN:-build/examples/train}
[[ -x $bin ]] || { echo "soak: build first (cmake --build build --target train)" >&2; exit 2; }
[[ -e $dir ]] && { echo "soak: $dir exists; remove it or name another" >&2; exit 2; }
mkdir -p "$dir"
"$bin" --run-dir "$dir/run" --time-budget "$seconds" --iterations 1000000 --no-eval "$@" \
  > "$dir/train.out" 2>&1 &
pid=$!
start=$(date +%s)
echo "minute,rss_mb" > "$dir/rss.csv"
while sleep 60 && kill -0 "$pid" 2> /dev/null; do
  kb=$(awk '/VmRSS/ {print $2}' "/proc/$pid/status" 2> /dev/null || true)
  [[ -n $kb ]] && awk -v m=$((($(date +%s) - start) / 60)) -v kb="$kb" \
    'BEGIN {printf "%d,%.1f\n", m, kb / 1024}' >> "$dir/rss.csv"
done
wait "$pid"
report "$dir"
