// The body of icp_terms.comp and icp_terms_many.comp (see node_tables.glsl).
// Point-to-plane ICP terms (paper eq. 4) for a strided sample of surfels: warp (eqs. 1-2),
// project, bilinearly sample the observed point, normal and semantic scores (all four corners
// valid), reject by distance and normal angle, weight by the semantic agreement rho, and write
// one row per sample: residual and its Jacobian with respect to the global rigid transform and
// the surfel's 4 ED nodes. Cost and correspondence count go to per-workgroup partials.
//
// rho (semantic_mode): 0 -> 1 (SuPer); 1 -> exp(-jsd_scale JSD(s_i || s_o)) (Semantic-SuPer);
// 2 -> 1 when argmax s_i == argmax s_o, else the pair is rejected (NoSoftLabel).
//
// Row layout (48 floats): [0] r, [1] valid, [2..3] unused, [4..7] node ids (uint bits),
// [8..11] dr/dq_g, [12..14] dr/dt_g, [15] unused, then per node k: [16+8k .. 19+8k] dr/dq_k,
// [20+8k .. 22+8k] dr/db_k, [23+8k] unused. CPU reference: icp_terms_reference in
// tracker/src/surfel_kernels_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "warp.glsl"
#include "node_tables.glsl"
#include "semantics.glsl"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Normals { vec4 normals[]; };
layout(set = 0, binding = 2, std430) readonly buffer NodeIds { uvec4 node_ids[]; };
layout(set = 0, binding = 3, std430) readonly buffer Weights { vec4 weights[]; };
SS_NODE_TABLE(4, Nodes, EdNode, nodes)
layout(set = 0, binding = 5, rgba32f) uniform readonly image2D observed_points;
layout(set = 0, binding = 6, rgba32f) uniform readonly image2D observed_normals;
layout(set = 0, binding = 7, std430) writeonly buffer Rows { vec4 rows[]; };
layout(set = 0, binding = 8, std430) writeonly buffer Partials { float partials[]; };
SS_NODE_TABLE(9, Affine, EdAffine, affine)
layout(set = 0, binding = 10, std430) readonly buffer SurfelScores { vec4 surfel_scores[]; };
layout(set = 0, binding = 11, std430) readonly buffer FrameScores { vec4 frame_scores[]; };

layout(push_constant) uniform Push { IcpParams p; };

#define REDUCE_WIDTH 2
#define REDUCE_OUTPUT partials
#include "reduce.glsl"
#include "jacobian_rows.glsl"

// rho of surfel s against the scores bilinearly sampled around pixel i0; < 0: rejected.
float semantic_weight(uint s, ivec2 i0, vec2 f) {
  if (p.semantic_mode == 0u) return 1.0;
  const uint G = p.class_groups;
  const uint W = p.camera.width;
  const uint i00 = uint(i0.y) * W + uint(i0.x), i01 = i00 + W;
  vec4 si[MAX_CLASS_GROUPS], so[MAX_CLASS_GROUPS];
  for (uint g = 0; g < MAX_CLASS_GROUPS; ++g) {
    si[g] = vec4(0.0);
    so[g] = vec4(0.0);
  }
  for (uint g = 0; g < G; ++g) {
    si[g] = surfel_scores[s * G + g];
    so[g] = mix(mix(frame_scores[i00 * G + g], frame_scores[(i00 + 1) * G + g], f.x),
                mix(frame_scores[i01 * G + g], frame_scores[(i01 + 1) * G + g], f.x), f.y);
  }
  if (p.semantic_mode == 2u) return argmax_class(si, G) == argmax_class(so, G) ? 1.0 : -1.0;
  return exp(-p.jsd_scale * jsd(si, so, G));
}

void main() {
  const uint row = gl_GlobalInvocationID.x;
  float acc[REDUCE_WIDTH];
  acc[0] = 0.0;
  acc[1] = 0.0;
  const uint s = row * p.stride;
  if (row < p.row_count) {
    invalid_row(row);  // until a pair is found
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
              const float rho = semantic_weight(s, i0, f);
              if (rho >= 0.0) {
                const float scale = p.sqrt_weight * sqrt(rho);
                const float r = scale * dot(no, pw - po);
                write_row(row, r, 0.0, scale * no, p.global.q, x, y, ids, w);
                acc[0] = r * r;
                acc[1] = 1.0;
              }
            }
          }
        }
      }
    }
  }
  reduce_workgroup(acc, gl_WorkGroupID.x);
}
