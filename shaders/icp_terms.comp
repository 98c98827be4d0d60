#version 460
// Point-to-plane ICP terms (paper eq. 4) for a strided sample of surfels: warp (eqs. 1-2),
// project, bilinearly sample the observed point and normal (all four corners valid), reject by
// distance and normal angle, and write one row per sample: residual and its Jacobian with
// respect to the global rigid transform and the surfel's 4 ED nodes. Cost and correspondence
// count go to per-workgroup partials (reduce.glsl).
//
// Row layout (48 floats): [0] r, [1] valid, [2..3] unused, [4..7] node ids (uint bits),
// [8..11] dr/dq_g, [12..14] dr/dt_g, [15] unused, then per node k: [16+8k .. 19+8k] dr/dq_k,
// [20+8k .. 22+8k] dr/db_k, [23+8k] unused. CPU reference: tracker/src/icp_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "warp.glsl"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Normals { vec4 normals[]; };
layout(set = 0, binding = 2, std430) readonly buffer NodeIds { uvec4 node_ids[]; };
layout(set = 0, binding = 3, std430) readonly buffer Weights { vec4 weights[]; };
layout(set = 0, binding = 4, std430) readonly buffer Nodes { EdNode nodes[]; };
layout(set = 0, binding = 5, rgba32f) uniform readonly image2D observed_points;
layout(set = 0, binding = 6, rgba32f) uniform readonly image2D observed_normals;
layout(set = 0, binding = 7, std430) writeonly buffer Rows { float rows[]; };
layout(set = 0, binding = 8, std430) writeonly buffer Partials { float partials[]; };
layout(set = 0, binding = 9, std430) readonly buffer Affine { EdAffine affine[]; };

layout(push_constant) uniform Push { IcpParams p; };

#define REDUCE_WIDTH 2
#define REDUCE_OUTPUT partials
#include "reduce.glsl"

const uint ROW = 48;

void main() {
  const uint row = gl_GlobalInvocationID.x;
  float acc[REDUCE_WIDTH];
  acc[0] = 0.0;
  acc[1] = 0.0;
  const uint s = row * p.stride;
  if (row < p.row_count) {
    const uint base = row * ROW;
    for (uint k = 0; k < ROW; ++k) rows[base + k] = 0.0;
    bool valid = false;
    if (s < p.surfel_count) {
      const vec3 x = positions[s].xyz;
      const vec3 nrm = normals[s].xyz;
      const uvec4 ids = node_ids[s];
      const vec4 w = weights[s];
      vec3 y = vec3(0.0), ny = vec3(0.0);
      [[unroll]] for (int k = 0; k < 4; ++k) {
        const EdAffine a = affine[ids[k]];
        y += w[k] * affine_point(a, x);
        ny += w[k] * affine_direction(a, nrm);
      }
      const vec3 pw = quat_rotate(p.global.q, y) + p.global.t.xyz;
      const vec3 nw = normalize(quat_rotate(p.global.q, ny));
      const vec4 K = p.camera.intrinsics;
      if (pw.z > 1e-4) {
        const vec2 uv = vec2(K.x * pw.x / pw.z + K.z, K.y * pw.y / pw.z + K.w);
        const ivec2 i0 = ivec2(floor(uv));
        if (i0.x >= 0 && i0.y >= 0 && i0.x + 1 < int(p.camera.width) && i0.y + 1 < int(p.camera.height)) {
          const vec2 f = uv - vec2(i0);
          const vec4 p00 = imageLoad(observed_points, i0), p10 = imageLoad(observed_points, i0 + ivec2(1, 0));
          const vec4 p01 = imageLoad(observed_points, i0 + ivec2(0, 1)), p11 = imageLoad(observed_points, i0 + ivec2(1, 1));
          const vec4 n00 = imageLoad(observed_normals, i0), n10 = imageLoad(observed_normals, i0 + ivec2(1, 0));
          const vec4 n01 = imageLoad(observed_normals, i0 + ivec2(0, 1)), n11 = imageLoad(observed_normals, i0 + ivec2(1, 1));
          if (min(min(p00.w, p10.w), min(p01.w, p11.w)) > 0.5 && min(min(n00.w, n10.w), min(n01.w, n11.w)) > 0.5) {
            const vec3 po = mix(mix(p00.xyz, p10.xyz, f.x), mix(p01.xyz, p11.xyz, f.x), f.y);
            const vec3 no = normalize(mix(mix(n00.xyz, n10.xyz, f.x), mix(n01.xyz, n11.xyz, f.x), f.y));
            if (length(pw - po) <= p.max_distance_m && dot(nw, no) >= p.min_normal_cos) {
              valid = true;
              const float r = p.sqrt_weight * dot(no, pw - po);
              rows[base + 0] = r;
              rows[base + 1] = 1.0;
              for (int k = 0; k < 4; ++k) rows[base + 4 + k] = uintBitsToFloat(ids[k]);
              vec3 J[4];
              quat_rotate_jacobian(p.global.q, y, J);
              [[unroll]] for (int c = 0; c < 4; ++c) rows[base + 8 + c] = p.sqrt_weight * dot(no, J[c]);
              [[unroll]] for (int c = 0; c < 3; ++c) rows[base + 12 + c] = p.sqrt_weight * no[c];
              // d r / d y = n_o^T R_g: rotate n_o by the inverse global rotation.
              const vec4 qi = vec4(-p.global.q.xyz, p.global.q.w);
              const vec3 m = quat_rotate(qi, no);
              [[unroll]] for (int k = 0; k < 4; ++k) {
                const EdNode nd = nodes[ids[k]];
                quat_rotate_jacobian(nd.q, x - nd.g.xyz, J);
                const uint o = base + 16 + 8 * uint(k);
                [[unroll]] for (int c = 0; c < 4; ++c) rows[o + c] = p.sqrt_weight * w[k] * dot(m, J[c]);
                [[unroll]] for (int c = 0; c < 3; ++c) rows[o + 4 + c] = p.sqrt_weight * w[k] * m[c];
              }
              acc[0] = r * r;
              acc[1] = 1.0;
            }
          }
        }
      }
    }
  }
  reduce_workgroup(acc, gl_WorkGroupID.x);
}
