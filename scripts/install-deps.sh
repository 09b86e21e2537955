#!/usr/bin/env bash
# Installs what wmloco needs from Debian's packages. Idempotent: packages already present are
# left alone. Usage: scripts/install-deps.sh [--optional]
#   (default)   the compiler, CMake, and the headers' dependencies (Eigen, FCL, libccd) + Catch2
#   --optional  also the peers used by the MuJoCo example and the benchmarks' anchors
set -euo pipefail
required=(g++ cmake make libeigen3-dev libfcl-dev libccd-dev catch2)
optional=(libmujoco-dev libqhull-dev libtorch-dev libopenblas0-pthread libembree-dev python3-torch)
wanted=("${required[@]}")
[[ "${1:-}" == "--optional" ]] && wanted+=("${optional[@]}")

missing=()
for p in "${wanted[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#wanted[@]} packages present"
  exit 0
fi
sudo=""
[[ $(id -u) -ne 0 ]] && sudo="sudo"
echo "install-deps: installing ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
