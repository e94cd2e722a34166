#!/usr/bin/env bash
# Installs dependencies, builds aonav with warnings as errors, and runs every test (ctest).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD_DIR="${AONAV_BUILD_DIR:-build}"
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DAONAV_WARNINGS_AS_ERRORS=ON \
  -DAONAV_BUILD_BENCHMARKS=ON
cmake --build "$BUILD_DIR" -j"$(nproc)"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)"
