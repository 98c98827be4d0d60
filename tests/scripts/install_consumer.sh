# `cmake --install` gives a package another CMake project finds with find_package(semsuper) and
# links; the consumer runs a CPU reference and lists the embedded kernels; the installed
# executable runs.
source "$(dirname "$0")/common.sh"
work=$(scratch)
cmake --install "$BINARY_DIR" --prefix "$work/prefix" >/dev/null || fail "install failed"
[ -x "$work/prefix/bin/semsuper" ] || fail "semsuper executable not installed"
[ -f "$work/prefix/include/semsuper/engine/context.h" ] || fail "engine headers not installed"
[ -f "$work/prefix/include/semsuper/shaders/kernel_id.h" ] || fail "kernel table header not installed"
cmake -S "$SOURCE_DIR/tests/consumer" -B "$work/build" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=Release >"$work/log" 2>&1 || { cat "$work/log"; fail "consumer configure failed"; }
cmake --build "$work/build" >>"$work/log" 2>&1 || { cat "$work/log"; fail "consumer build failed"; }
out=$("$work/build/consumer")
echo "$out"
echo "$out" | grep -q "depth_to_points" || fail "consumer did not list kernels"
echo "$out" | grep -q "point 0.0100 0.0025 0.5000" || fail "consumer computed a wrong point"
"$work/prefix/bin/semsuper" --version | grep -q semsuper || fail "installed semsuper does not run"
rm -rf "$work"
echo "ok"
