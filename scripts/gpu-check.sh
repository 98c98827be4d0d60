#!/usr/bin/env bash
# The GPU check (docs/performance.md, "On a real GPU"): a Release build, the Vulkan devices, the
# kernel tests on the chosen device (not lavapipe), and `bench --preset lab --frames 12`, with
# the JSON and the logs in one folder. Made to run in minutes on a GPU machine that has the
# build's packages (scripts/install-deps.sh) and a Vulkan driver; on a machine with lavapipe
# alone it is a dry run of the same steps (SEMSUPER_GPU_CHECK_DEVICE=llvmpipe).
#
#   scripts/gpu-check.sh [OUT]        OUT: the folder for results (default gpu-check/)
set -uo pipefail
cd "$(dirname "$0")/.."
out="${1:-gpu-check}"
build="${SEMSUPER_GPU_BUILD:-build-gpu}"
mkdir -p "$out"
log() { echo "gpu-check: $*" | tee -a "$out/gpu-check.log"; }
start=$(date +%s)
: > "$out/gpu-check.log"

# A Vulkan loader and a driver that is not the CPU's, else one line saying so. (grep reads all
# of ldconfig's list: with -q it stops at the match, ldconfig dies of SIGPIPE, and under
# pipefail the loader reads as missing.)
if ! ldconfig -p 2>/dev/null | grep 'libvulkan\.so\.1' > /dev/null; then
  log "no Vulkan loader (libvulkan.so.1): install libvulkan1 and the GPU's Vulkan driver"
  exit 3
fi

log "building Release in $build ($(nproc) cores)"
# A configured build folder is built as it is (SEMSUPER_GPU_BUILD=build reuses the main one).
configure=(cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSEMSUPER_ROS=OFF
           -DSEMSUPER_PYTHON=OFF)
[ -f "$build/CMakeCache.txt" ] && configure=(true)
if ! { "${configure[@]}" && cmake --build "$build" --parallel "$(nproc)"; } \
       > "$out/build.log" 2>&1; then
  log "the build failed (last lines of $out/build.log):"
  tail -5 "$out/build.log"
  exit 1
fi
S="$build/tools/semsuper"

# The devices the loader reports, and the one semsuper picks (a discrete GPU first).
"$S" info > "$out/info.txt" 2>&1
rc=$?
if [ $rc -ne 0 ]; then
  log "no usable Vulkan device ($(tail -1 "$out/info.txt"))"
  exit 3
fi
device="${SEMSUPER_GPU_CHECK_DEVICE:-}"
chosen=$(sed -n 's/^  name  *//p' "$out/info.txt" | head -1)
[ -n "$device" ] || device="$chosen"
type=$(sed -n 's/^  type  *//p' "$out/info.txt" | head -1)
log "device: $chosen ($type); the check runs on: $device"
if [ "$type" = "cpu" ] && [ -z "${SEMSUPER_GPU_CHECK_DEVICE:-}" ]; then
  log "the only Vulkan device is a CPU driver: the GPU has no Vulkan driver here (a dry run follows)"
fi

# The kernel tests against their CPU references on that device (validation layers when present).
log "kernel tests on $device"
SEMSUPER_DEVICE="$device" "$build/tests/semsuper_gpu_tests" --reporter compact \
  > "$out/gpu-tests.log" 2>&1
rc=$?
log "kernel tests: $(grep -E "^(Passed|Failed|test cases)" "$out/gpu-tests.log" | tail -1) (exit $rc)"

# The frame's timings: lab, 12 frames, noisy segmentation (the figures of docs/performance.md).
log "bench --preset lab --frames 12"
SEMSUPER_DEVICE="$device" "$S" bench --preset lab --frames 12 --segmentation noisy \
  --out "$out/bench.json" > "$out/bench.log" 2>&1
brc=$?
if [ $brc -eq 0 ]; then
  log "$(grep -E "^bench:" "$out/bench.log" | tail -1)"
else
  log "bench failed (exit $brc): $(tail -1 "$out/bench.log")"
fi
log "done in $(( $(date +%s) - start )) s; results in $out/ (info.txt, gpu-tests.log, bench.json, bench.log)"
[ $rc -eq 0 ] && [ $brc -eq 0 ]
