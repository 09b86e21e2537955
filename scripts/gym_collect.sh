#!/usr/bin/env bash
# Copies the finished Gymnasium benchmark runs (runs/gym/<task>-<seed> with a result.json) into
# docs/results/gym/runs/: each run's config.cfg, log.csv and result.json; and, with compare_runs
# built, one figure per task with a line per seed (return and episode length over env steps).
set -euo pipefail
cd "$(dirname "$0")/.."
compare=${COMPARE_RUNS:-build/examples/compare_runs}
out=docs/results/gym
declare -A seeds_of
for dir in runs/gym/*/; do
  run=$(basename "$dir")
  [[ -f $dir/result.json ]] || { echo "gym_collect: $run unfinished, skipped"; continue; }
  mkdir -p "$out/runs/$run"
  cp "$dir/config.cfg" "$dir/log.csv" "$dir/result.json" "$out/runs/$run/"
  task=${run%-*}
  seeds_of[$task]+="${seeds_of[$task]:+,}$dir"
done
if [[ -x $compare ]]; then
  for task in "${!seeds_of[@]}"; do
    labels=$(echo "${seeds_of[$task]}" | tr ',' '\n' | sed 's|.*-\([0-9]*\)/$|seed \1|' | paste -sd,)
    "$compare" --runs "${seeds_of[$task]}" --labels "$labels" --out "$out/figures/$task" > /dev/null
    # the locomotion charts (terrain level, world model, AMP) say nothing here
    rm -f "$out/figures/$task"/{mean_terrain_level,wm_total,wm_depth,amp_total}.png
  done
else
  echo "gym_collect: no $compare, figures skipped"
fi
