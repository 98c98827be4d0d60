// The body of flow_terms.comp and flow_terms_many.comp (see node_tables.glsl).
// Optical-flow correspondence terms for a strided sample of surfels. The model is in the
// previous frame's camera frame (the last commit), so a surfel's previous projection is
// u0 = pi(x) of its unwarped position. The flow map holds, per pixel of the previous frame,
// the forward flow (xy), the previous depth (z) and a validity flag (w: forward-backward
// consistent, neither pixel excluded, depth present). A surfel whose nearest pixel q0 is valid
// and whose depth is within max_depth_gap_rel of the previous depth there (visible, not
// occluded) gets the target t = u0 + flow(q0); the residual is the offset pi(p~) - t of the
// warped surfel in pixels converted to metres at its depth, r_u = sw (z / f_x)(u - t_u), with
// sw = sqrt(weight) times the square root of the Huber IRLS weight min(1, huber_px / |u - t|).
// With u = f_x x / z + c_x this is r_u = sw (x + z (c_x - t_u) / f_x): linear in the warped
// point p~ = (x, y, z), so its derivative sw (1, 0, (c_x - t_u) / f_x) is exact (sw held). Sample k writes rows 2k and 2k + 1 (icp_terms' layout); samples without a
// target write two invalid rows (flag 0; the rest is not read). CPU reference: flow_terms_reference (tracker/src/
// flow_terms_reference.cpp).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "warp.glsl"
#include "node_tables.glsl"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer NodeIds { uvec4 node_ids[]; };
layout(set = 0, binding = 2, std430) readonly buffer Weights { vec4 weights[]; };
SS_NODE_TABLE(3, Nodes, EdNode, nodes)
SS_NODE_TABLE(4, Affine, EdAffine, affine)
layout(set = 0, binding = 5, rgba32f) uniform readonly image2D flow_map;
layout(set = 0, binding = 6, std430) writeonly buffer Rows { vec4 rows[]; };
layout(set = 0, binding = 7, std430) writeonly buffer Partials { float partials[]; };

layout(push_constant) uniform Push { FlowTermsParams p; };

#define REDUCE_WIDTH 2
#define REDUCE_OUTPUT partials
#include "reduce.glsl"
#include "jacobian_rows.glsl"

void main() {
  const uint sample_index = gl_GlobalInvocationID.x;
  float acc[REDUCE_WIDTH];
  acc[0] = 0.0;
  acc[1] = 0.0;
  const uint s = sample_index * p.stride;
  if (sample_index < p.row_count) {
    const uint row = 2u * sample_index;
    bool wrote = false;
    if (s < p.surfel_count) {
      const vec3 x = positions[s].xyz;
      const vec4 K = p.camera.intrinsics;
      if (x.z > 1e-4) {
        const vec2 u0 = vec2(K.x * x.x / x.z + K.z, K.y * x.y / x.z + K.w);
        const ivec2 q0 = ivec2(round(u0));
        if (q0.x >= 0 && q0.y >= 0 && q0.x < int(p.camera.width) && q0.y < int(p.camera.height)) {
          const vec4 f = imageLoad(flow_map, q0);
          if (f.w > 0.5 && abs(x.z - f.z) <= p.max_depth_gap_rel * x.z) {
            const uvec4 ids = node_ids[s];
            const vec4 w = weights[s];
            vec3 y = vec3(0.0);
            [[unroll]] for (int k = 0; k < 4; ++k) y += w[k] * affine_point(affine[ids[k]], x);
            const vec3 pw = quat_rotate(p.global.q, y) + p.global.t.xyz;
            if (pw.z > 1e-4) {
              const vec2 uv = vec2(K.x * pw.x / pw.z + K.z, K.y * pw.y / pw.z + K.w);
              const vec2 t = u0 + f.xy;
              const vec2 e = uv - t;
              const float len = length(e);
              const float huber = len > p.huber_px ? sqrt(p.huber_px / len) : 1.0;
              const float sw = p.sqrt_weight * huber;
              const float ru = sw * pw.z / K.x * e.x;
              const float rv = sw * pw.z / K.y * e.y;
              write_row(row, ru, 0.0, sw * vec3(1.0, 0.0, (K.z - t.x) / K.x), p.global.q, x, y, ids, w);
              write_row(row + 1, rv, 0.0, sw * vec3(0.0, 1.0, (K.w - t.y) / K.y), p.global.q, x, y, ids, w);
              acc[0] = ru * ru + rv * rv;
              acc[1] = 1.0;
              wrote = true;
            }
          }
        }
      }
    }
    if (!wrote) {  // invalid rows: only the flag is read
      invalid_row(row);
      invalid_row(row + 1);
    }
  }
  reduce_workgroup(acc, gl_WorkGroupID.x);
}
