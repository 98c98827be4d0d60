// The body of warp_surfels.comp and warp_surfels_many.comp (see node_tables.glsl).
// Commit of the estimated deformation (paper eqs. 1-2) to every surfel: positions and normals
// are warped in place. CPU reference: tracker/src/warp_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "warp.glsl"
#include "node_tables.glsl"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) buffer Positions { vec4 positions[]; };  // xyz, radius
layout(set = 0, binding = 1, std430) buffer Normals { vec4 normals[]; };      // xyz, confidence
layout(set = 0, binding = 2, std430) readonly buffer NodeIds { uvec4 node_ids[]; };
layout(set = 0, binding = 3, std430) readonly buffer Weights { vec4 weights[]; };
SS_NODE_TABLE(4, Affine, EdAffine, affine)

layout(push_constant) uniform Push { WarpParams p; };

void main() {
  const uint s = gl_GlobalInvocationID.x;
  if (s >= p.surfel_count) return;
  const vec4 pos = positions[s];
  const vec4 nrm = normals[s];
  const uvec4 ids = node_ids[s];
  const vec4 w = weights[s];
  vec3 y = vec3(0.0), ny = vec3(0.0);
  [[unroll]] for (int k = 0; k < 4; ++k) {
    const EdAffine a = affine[ids[k]];
    y += w[k] * affine_point(a, pos.xyz);
    ny += w[k] * affine_direction(a, nrm.xyz);
  }
  positions[s] = vec4(quat_rotate(p.global.q, y) + p.global.t.xyz, pos.w);
  normals[s] = vec4(normalize(quat_rotate(p.global.q, ny)), nrm.w);
}
