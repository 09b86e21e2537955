#!/usr/bin/env bash
# Installs what wmloco needs from Debian's packages. Idempotent: packages already present are
# left alone. Usage: scripts/install-deps.sh [--tests | --optional]
#   (default)   the compiler, CMake, and the headers' dependencies (Eigen, FCL, libccd) + Catch2
#   --tests     also MuJoCo, so the MuJoCo cross-checks and the Gymnasium tasks' tests run
#   --optional  also the peers used by the benchmarks' anchors (libtorch, Embree, PyTorch)
set -euo pipefail
required=(g++ cmake make libeigen3-dev libfcl-dev libccd-dev catch2)
# Debian's MuJoCo CMake config names libqhull's headers without depending on the package
tests=(libmujoco-dev libqhull-dev)
optional=(libtorch-dev libopenblas0-pthread libembree-dev python3-torch)
wanted=("${required[@]}")
case "${1:-}" in
  "") ;;
  --tests) wanted+=("${tests[@]}") ;;
  --optional) wanted+=("${tests[@]}" "${optional[@]}") ;;
  *) echo "install-deps: unknown option '$1' (--tests, --optional)" >&2; exit 2 ;;
esac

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
