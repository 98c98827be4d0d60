# `cmake --install` gives a package another CMake project finds with find_package(semsuper) and
# links; the consumer runs a CPU reference and lists the embedded kernels; the installed
# executable runs; with the Python module, the installed package imports from the prefix.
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
if grep -q "^SEMSUPER_PYTHON:BOOL=ON" "$BINARY_DIR/CMakeCache.txt"; then
  site=$(sed -n 's/^SEMSUPER_PYTHON_INSTALL_DIR:STRING=//p' "$BINARY_DIR/CMakeCache.txt")
  python=$(sed -n 's/^_Python3_EXECUTABLE:INTERNAL=//p' "$BINARY_DIR/CMakeCache.txt")
  [ -f "$work/prefix/$site/semsuper/__init__.pyi" ] || fail "Python package not installed in $site"
  (cd "$work" && PYTHONPATH="$work/prefix/$site" "$python" -c \
    "import semsuper, sys; assert semsuper.__file__.startswith(sys.argv[1]); print(semsuper.param_names()[0])" \
    "$work/prefix") || fail "the installed Python module does not import"
fi
rm -rf "$work"
echo "ok"
