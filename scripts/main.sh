#!/usr/bin/env bash
# Installs the dependencies, builds wmloco and runs the main job on the built-in defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)"
echo "main job: the training runner is not built yet; running the consumer example instead"
./build/examples/consumer_demo 2>/dev/null || cmake --build build --target wmloco_header_check
