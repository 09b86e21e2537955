#!/usr/bin/env bash
# Installs what wmloco needs from Debian's packages. Idempotent: packages already present are
# left alone. Usage: scripts/install-deps.sh [--tests | --optional]
#   (default)   the compiler, CMake, and the headers' dependencies (Eigen, FCL, libccd)
#   --tests     also Catch2, MuJoCo, python3-onnx and OpenMPI, so the MuJoCo cross-checks, the
#               Gymnasium tasks' tests, the ONNX export's parity tests and the MPI tests run
#   --optional  also the peers used by the benchmarks' anchors (libtorch, Embree, PyTorch)
set -euo pipefail
required=(g++ cmake make libeigen3-dev libfcl-dev libccd-dev)
# Catch2 for the tests; Debian's MuJoCo CMake config names libqhull's headers and calls
# find_dependency(OpenGL) without depending on either package; onnx and numpy for the ONNX
# export's parity tests (tools/onnx_check.py); OpenMPI for data-parallel training and its tests
tests=(catch2 libmujoco-dev libqhull-dev libgl-dev libopengl-dev python3-onnx python3-numpy
       openmpi-bin libopenmpi-dev)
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
if [[ $(id -u) -ne 0 ]]; then
  if ! command -v sudo > /dev/null; then
    echo "install-deps: missing ${missing[*]}; run this script as root (there is no sudo), or" \
      "install them with apt-get" >&2
    exit 1
  fi
  sudo="sudo"
fi
# env passes the variable through sudo's env_reset; the lock timeout waits out a first boot's
# unattended upgrades instead of failing on apt's lock
apt=($sudo env DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=600)
echo "install-deps: installing ${missing[*]}"
"${apt[@]}" update -qq
"${apt[@]}" install -y -q --no-install-recommends "${missing[@]}"
