#version 460
// Splat rendering, visibility: every surfel is an oriented disc; for each pixel of its footprint
// whose ray meets the disc, pass 0 keeps the nearest depth (atomicMin on the float bits, which
// order like positive floats) and pass 1 the lowest surfel index at exactly that depth, so the
// result is deterministic. Both maps must be cleared to 0xffffffff first.
// CPU reference: tracker/src/splat_reference.cpp (splat_render_reference).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "splat.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Normals { vec4 normals[]; };
layout(set = 0, binding = 2, std430) buffer DepthMap { uint depth_map[]; };
layout(set = 0, binding = 3, std430) buffer IndexMap { uint index_map[]; };

layout(push_constant) uniform Push { SplatParams p; };

void main() {
  const uint s = gl_GlobalInvocationID.x;
  if (s >= p.surfel_count) return;
  const vec4 K = p.camera.intrinsics;
  const vec3 c = view_point(p.view_row0, p.view_row1, p.view_row2, positions[s].xyz);
  const vec3 n = view_direction(p.view_row0, p.view_row1, p.view_row2, normals[s].xyz);
  if (!(c.z > p.near_m) || !(positions[s].w > 0.0)) return;
  const float r = splat_radius(K, positions[s].w, c.z);
  // The disc projects inside a circle of f r / (z - r) pixels around its centre's projection.
  const float reach = min(p.max_splat_px, max(K.x, K.y) * r / max(c.z - r, p.near_m));
  const vec2 centre = vec2(K.x * c.x / c.z + K.z, K.y * c.y / c.z + K.w);
  const int R = int(ceil(reach));
  const ivec2 lo = max(ivec2(round(centre)) - R, ivec2(0));
  const ivec2 hi = min(ivec2(round(centre)) + R, ivec2(int(p.camera.width) - 1, int(p.camera.height) - 1));
  for (int y = lo.y; y <= hi.y; ++y)
    for (int x = lo.x; x <= hi.x; ++x) {
      float z;
      if (!disc_depth(K, vec2(x, y), c, n, r, z) || !(z > p.near_m)) continue;
      const uint i = uint(y) * p.camera.width + uint(x);
      const uint bits = floatBitsToUint(z);
      if (p.pass_index == 0u) atomicMin(depth_map[i], bits);
      else if (depth_map[i] == bits) atomicMin(index_map[i], s);
    }
}
