#!/usr/bin/env bash
# README command 2: install, build and run the whole test suite through ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
# SEMSUPER_ROS=ON: install-deps.sh installed ROS, so a ROS part that is not found fails here.
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DSEMSUPER_ROS=ON
cmake --build build --parallel "$(nproc)"
ctest --test-dir build --output-on-failure --parallel "$(nproc)" "$@"
