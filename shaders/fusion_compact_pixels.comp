#version 460
// fusion_compact_pixels: the pixels fusion_merge flagged as new-surfel candidates (flag 2), in
// pixel order, each as four vec4s: point, normal, attributes (radius, confidence) and (pixel
// index as uint bits, 0, 0, 0); and the number of merged pixels (flag 1). offsets: 2 (run_count
// + 1) uints, the candidates' scan then the merged pixels' (totals at [run_count] and
// [2 run_count + 1]). Passes: fusion_compact.glsl. CPU reference:
// tracker/src/fusion_compact_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "fusion_compact.glsl"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Flags { uint flags[]; };
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D points;
layout(set = 0, binding = 2, rgba32f) uniform readonly image2D normals;
layout(set = 0, binding = 3, rgba32f) uniform readonly image2D attributes;
layout(set = 0, binding = 4, std430) buffer Offsets { uint offsets[]; };
layout(set = 0, binding = 5, std430) writeonly buffer Candidates { vec4 candidates[]; };

layout(push_constant) uniform Push { CompactParams p; };

const uint MERGED = 1u, NEW_CANDIDATE = 2u;

void main() {
  const uint R = p.run_count;
  if (p.pass_index == 1u) {
    COMPACT_SCAN_COUNTS(offsets, 0u, R)
    COMPACT_SCAN_COUNTS(offsets, R + 1u, R)
    return;
  }
  const uint run = gl_GlobalInvocationID.x;
  if (run >= R) return;
  const uint first = run * p.run_length, last = min(first + p.run_length, p.count);
  if (p.pass_index == 0u) {
    uint n = 0u, merged = 0u;
    for (uint i = first; i < last; ++i) {
      const uint f = flags[i];
      n += f == NEW_CANDIDATE ? 1u : 0u;
      merged += f == MERGED ? 1u : 0u;
    }
    offsets[run] = n;
    offsets[R + 1u + run] = merged;
    return;
  }
  uint to = 4u * offsets[run];
  for (uint i = first; i < last; ++i) {
    if (flags[i] != NEW_CANDIDATE) continue;
    const ivec2 pix = ivec2(i % p.width, i / p.width);
    candidates[to] = imageLoad(points, pix);
    candidates[to + 1u] = imageLoad(normals, pix);
    candidates[to + 2u] = imageLoad(attributes, pix);
    candidates[to + 3u] = vec4(uintBitsToFloat(i), 0.0, 0.0, 0.0);
    to += 4u;
  }
}
