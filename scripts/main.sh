#!/usr/bin/env bash
# Installs the dependencies, builds the train example and runs the main job: WM-LOCO on the
# reference stepper with the default configuration for a 15-minute budget, then the Easy-tier
# evaluation; then the shipped walking policy (models/pretrained/g1_flat_ppo) under the flat
# protocol and as a 10 s video. Extra arguments go to the train program (e.g. --time-budget 3600).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DWMLOCO_BUILD_TESTS=OFF
cmake --build build -j "$(scripts/jobs.sh)" --target train evaluate rollout_view
run_dir=runs/main
if [[ -d "$run_dir" ]]; then
  run_dir="runs/main-$(date +%Y%m%d-%H%M%S)"
fi
./build/examples/train --run-dir "$run_dir" --time-budget 900 "$@"
# what a trained policy does: the shipped flat-ground walker, 50 episodes of 20 s
./build/examples/evaluate --pretrained g1_flat_ppo --out "$run_dir/pretrained_g1_flat_ppo"
./build/examples/rollout_view --pretrained g1_flat_ppo --out "$run_dir/rollout_g1_flat_ppo"
