// The body of splat_depth.comp and splat_depth64.comp (SPLAT_DEPTH_INT64 defined).
// Splat rendering, visibility: every surfel is an oriented disc; for each pixel of its footprint
// whose ray meets the disc the nearest depth wins, and at exactly that depth the lowest surfel
// index, so the result is deterministic.
// * splat_depth: pass 0 keeps the nearest depth (atomicMin on the float bits, which order like
//   positive floats), pass 1 the lowest index at that depth. Both maps must be cleared to
//   0xffffffff first.
// * splat_depth64 (devices with 64-bit buffer atomics): pass 0 keeps the minimum of (depth bits
//   << 32 | index) in one 64-bit atomicMin, the same winner for half the footprint walks; pass 1
//   (per pixel) unpacks it into the two maps. `packed` must be cleared to all ones first.
// CPU reference: tracker/src/splat_renderer_reference.cpp (splat_render_reference).
#extension GL_GOOGLE_include_directive : require
#ifdef SPLAT_DEPTH_INT64
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require
#endif
#include "common.glsl"
#include "splat.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Normals { vec4 normals[]; };
layout(set = 0, binding = 2, std430) buffer DepthMap { uint depth_map[]; };
layout(set = 0, binding = 3, std430) buffer IndexMap { uint index_map[]; };
#ifdef SPLAT_DEPTH_INT64
layout(set = 0, binding = 4, std430) buffer Packed { uint64_t packed[]; };
#endif

layout(push_constant) uniform Push { SplatParams p; };

void main() {
#ifdef SPLAT_DEPTH_INT64
  if (p.pass_index == 1u) {
    const uint i = gl_GlobalInvocationID.x;
    if (i >= p.camera.width * p.camera.height) return;
    const uint64_t v = packed[i];
    depth_map[i] = uint(v >> 32);
    index_map[i] = uint(v & 0xffffffffUL);
    return;
  }
#endif
  const uint s = gl_GlobalInvocationID.x;
  if (s >= p.surfel_count) return;
  const vec4 K = p.camera.intrinsics;
  const vec3 c = view_point(p.view_row0, p.view_row1, p.view_row2, positions[s].xyz);
  const vec3 n = view_direction(p.view_row0, p.view_row1, p.view_row2, normals[s].xyz);
  if (!(c.z > p.near_m) || !(positions[s].w > 0.0)) return;
  const float r = splat_radius(K, positions[s].w, c.z);
  const float reach = min(p.max_splat_px, splat_reach(K, c, r, p.near_m));
  const vec2 centre = vec2(K.x * c.x / c.z + K.z, K.y * c.y / c.z + K.w);
  // Only the pixels within reach of the exact centre, not a square around the rounded one (the
  // splat cost is per pixel visited and atomic).
  const ivec2 lo = max(ivec2(ceil(centre - reach)), ivec2(0));
  const ivec2 hi = min(ivec2(floor(centre + reach)), ivec2(int(p.camera.width) - 1, int(p.camera.height) - 1));
  for (int y = lo.y; y <= hi.y; ++y)
    for (int x = lo.x; x <= hi.x; ++x) {
      float z;
      if (!disc_depth(K, vec2(x, y), c, n, r, z) || !(z > p.near_m)) continue;
      const uint i = uint(y) * p.camera.width + uint(x);
      const uint bits = floatBitsToUint(z);
#ifdef SPLAT_DEPTH_INT64
      atomicMin(packed[i], (uint64_t(bits) << 32) | uint64_t(s));
#else
      if (p.pass_index == 0u) atomicMin(depth_map[i], bits);
      else if (depth_map[i] == bits) atomicMin(index_map[i], s);
#endif
    }
}
