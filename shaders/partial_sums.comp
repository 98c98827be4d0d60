#version 460
// Rows of WIDTH floats -> one row of sums per workgroup (reduce.glsl). The generic form of the
// solver's reduction, and its test. CPU reference: tracker/src/reduction.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_1D
layout(constant_id = 3) const uint WIDTH = 1;

layout(set = 0, binding = 0, std430) readonly buffer Rows { float rows[]; };
layout(set = 0, binding = 1, std430) writeonly buffer Partials { float partials[]; };

layout(push_constant) uniform Push { PartialSumsParams p; };

#define REDUCE_WIDTH WIDTH
#define REDUCE_OUTPUT partials
#include "reduce.glsl"

void main() {
  float acc[WIDTH];
  for (uint k = 0; k < WIDTH; ++k) acc[k] = 0.0;
  // Each invocation sums a contiguous run of rows, in order.
  const uint first = gl_GlobalInvocationID.x * p.rows_per_invocation;
  const uint last = min(first + p.rows_per_invocation, p.row_count);
  for (uint r = first; r < last; ++r)
    for (uint k = 0; k < WIDTH; ++k) acc[k] += rows[r * WIDTH + k];
  reduce_workgroup(acc, gl_WorkGroupID.x);
}
