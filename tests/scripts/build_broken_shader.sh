# A shader that does not compile fails the build with glslang's message; a good one builds and
# an edit to an included helper rebuilds it (depfiles).
source "$(dirname "$0")/common.sh"
work=$(scratch)
mkdir -p "$work/src/include"
cat >"$work/src/CMakeLists.txt" <<CMAKE
cmake_minimum_required(VERSION 3.20)
project(shader_probe LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
list(APPEND CMAKE_MODULE_PATH "$SOURCE_DIR/cmake")
include(GNUInstallDirs)
include(SemsuperShaders)
semsuper_add_shader_library(probe_shaders SOURCES \${CMAKE_CURRENT_SOURCE_DIR}/probe.comp
  INCLUDE_DIR \${CMAKE_CURRENT_SOURCE_DIR}/include HEADER_DIR probe)
CMAKE
cat >"$work/src/include/helper.glsl" <<'GLSL'
float helper(float x) { return 2.0 * x; }
GLSL
cat >"$work/src/probe.comp" <<'GLSL'
#version 460
#extension GL_GOOGLE_include_directive : require
#include "helper.glsl"
layout(local_size_x = 64) in;
layout(set = 0, binding = 0) buffer B { float v[]; };
void main() { v[gl_GlobalInvocationID.x] = helper(v[gl_GlobalInvocationID.x]); }
GLSL
cmake -S "$work/src" -B "$work/build" >/dev/null || fail "configure failed"
cmake --build "$work/build" >"$work/log1" 2>&1 || { cat "$work/log1"; fail "good shader did not build"; }
# Break the included helper: the dependant must rebuild, and fail with the compiler's message.
echo 'float helper(float x) { return undeclared_name * x; }' >"$work/src/include/helper.glsl"
if cmake --build "$work/build" >"$work/log2" 2>&1; then
  cat "$work/log2"; fail "broken shader built"
fi
grep -q "undeclared_name" "$work/log2" || { cat "$work/log2"; fail "build log lacks glslang's message"; }
grep -q "ERROR" "$work/log2" || fail "build log lacks an ERROR line"
rm -rf "$work"
echo "ok"
