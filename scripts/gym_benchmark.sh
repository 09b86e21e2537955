#!/usr/bin/env bash
# The Gymnasium benchmark of our PPO against CleanRL's published table: gym_train with its
# default (CleanRL) configuration for 1 M env steps per task and seed, each run in
# runs/gym/<task>-<seed>, its result.json appended to docs/results/gym/results.json (one record
# per run, with the exact command). Long: minutes per run, ~20 min for Humanoid on this machine.
#   scripts/gym_benchmark.sh [--seeds "1 2 3"] [--tasks "Hopper-v4 ..."] [--steps N]
set -euo pipefail
cd "$(dirname "$0")/.."
seeds="1 2 3"
tasks="Hopper-v4 Walker2d-v4 HalfCheetah-v4 InvertedPendulum-v4 Humanoid-v4 Ant-v4 Swimmer-v4 InvertedDoublePendulum-v4"
steps=1000000
while (($#)); do
  case "$1" in
    --seeds) seeds="$2"; shift 2 ;;
    --tasks) tasks="$2"; shift 2 ;;
    --steps) steps="$2"; shift 2 ;;
    *) echo "gym_benchmark: unknown option '$1' (--seeds, --tasks, --steps)" >&2; exit 2 ;;
  esac
done
bin=${GYM_TRAIN:-build/examples/gym_train}  # GYM_TRAIN: another build of the program
[[ -x $bin ]] || { echo "gym_benchmark: build first (cmake --build build --target gym_train)" >&2; exit 2; }
results=docs/results/gym/results.json
mkdir -p runs/gym "$(dirname "$results")"
for task in $tasks; do
  for seed in $seeds; do
    dir=runs/gym/$task-$seed
    if [[ -f $dir/result.json ]]; then echo "gym_benchmark: $dir done, skipped"; continue; fi
    if [[ -d $dir ]]; then resume=--resume; else resume=; fi
    "$bin" --task "$task" --seed "$seed" --steps "$steps" --threads 1 \
      --run-dir "$dir" $resume | tail -n 4
    flock "$results.lock" python3 scripts/gym_results.py add "$results" "$dir/result.json"
  done
done
python3 scripts/gym_results.py table "$results"
