#version 460
// Which surfel each pixel sees, deterministically: pass 0 keeps the nearest depth per pixel
// (atomicMin on the float bits, which order like the values for positive floats), pass 1 the
// lowest surfel index at exactly that depth. Both maps must be cleared to 0xffffffff first.
// CPU reference: tracker/src/fusion_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) buffer DepthMap { uint depth_map[]; };
layout(set = 0, binding = 2, std430) buffer IndexMap { uint index_map[]; };

layout(push_constant) uniform Push { IndexMapParams p; };

void main() {
  const uint s = gl_GlobalInvocationID.x;
  if (s >= p.surfel_count) return;
  const vec3 x = positions[s].xyz;
  if (x.z <= 1e-4) return;
  const vec4 K = p.camera.intrinsics;
  const ivec2 pix = ivec2(round(vec2(K.x * x.x / x.z + K.z, K.y * x.y / x.z + K.w)));
  if (pix.x < 0 || pix.y < 0 || pix.x >= int(p.camera.width) || pix.y >= int(p.camera.height)) return;
  const uint i = uint(pix.y) * p.camera.width + uint(pix.x);
  const uint z = floatBitsToUint(x.z);
  if (p.pass_index == 0u) atomicMin(depth_map[i], z);
  else if (depth_map[i] == z) atomicMin(index_map[i], s);
}
