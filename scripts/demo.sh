#!/usr/bin/env bash
# README command 1: install, build (Release) and run the demo. Outputs go to ./semsuper-demo.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build --parallel "$(nproc)"
./build/tools/semsuper demo --out semsuper-demo "$@"
