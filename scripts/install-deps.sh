#!/usr/bin/env bash
# Installs every Debian 12 package aonav needs to build, test and run (as root, or with sudo).
set -euo pipefail
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
packages=(
  build-essential cmake pkg-config git
  libeigen3-dev liboctomap-dev libfcl-dev libompl-dev
  libopencv-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev zlib1g-dev
  libassimp-dev libembree-dev librecast-dev libpcl-dev
  libcurl4-openssl-dev libssl-dev libcpp-httplib-dev libtinyxml2-dev python3
  libgtest-dev libgmock-dev libbenchmark-dev
  pybind11-dev python3-dev python3-numpy python3-pytest  # the Python module (python/) and its tests
  python3-pip python3-setuptools python3-wheel python3-venv  # pip install . offline (setup.py) and its test
  xtensor-dev  # .npy export of aonav pseudolabels
  clang libclang-rt-dev llvm  # the sanitizer stage and libFuzzer (runtimes; llvm-symbolizer for stacks)
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
