#version 460
// Render loss into the solver: for a strided sample of surfels, the gradient G = alpha g of
// weight * L with respect to the warped position (g from render_grad, unscaled; alpha =
// weight * stride / N) becomes one row with residual |G| / (2 sqrt(lambda)) and derivative
// sqrt(lambda) G / |G| with respect to the warped point, so that J^T r = G / 2 (the gradient of
// the cost, as for the ICP rows) and J^T J = lambda G G^T / |G|^2: a Gauss-Newton curvature of
// lambda = alpha kappa (f / z)^2 along the gradient (kappa per squared pixel, a parameter), the
// documented approximation (render_loss.h, docs/method.md). Residual and derivative both scale with sqrt(alpha), so
// the tracker records this with alpha = 1 next to the loss and scales the rows on the host once
// N is known (scale_rows). The row layout is icp_terms'. CPU reference:
// render_rows_reference (tracker/src/render_loss_reference.cpp).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "warp.glsl"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer NodeIds { uvec4 node_ids[]; };
layout(set = 0, binding = 2, std430) readonly buffer Weights { vec4 weights[]; };
layout(set = 0, binding = 3, std430) readonly buffer Nodes { EdNode nodes[]; };
layout(set = 0, binding = 4, std430) readonly buffer Affine { EdAffine affine[]; };
layout(set = 0, binding = 5, std430) readonly buffer Grad { vec4 grad[]; };
layout(set = 0, binding = 6, std430) writeonly buffer Rows { vec4 rows[]; };

layout(push_constant) uniform Push { RenderRowsParams p; };

#include "jacobian_rows.glsl"

void main() {
  const uint k = gl_GlobalInvocationID.x;
  if (k >= p.row_count) return;
  const uint s = k * p.stride;
  clear_row(k);
  if (s >= p.surfel_count) return;
  const vec3 g = grad[s].xyz;
  const float len = length(g);
  if (!(len > 0.0)) return;
  const vec3 x = positions[s].xyz;
  const uvec4 ids = node_ids[s];
  const vec4 w = weights[s];
  vec3 y = vec3(0.0);
  [[unroll]] for (int j = 0; j < 4; ++j) y += w[j] * affine_point(affine[ids[j]], x);
  const vec3 pw = quat_rotate(p.global.q, y) + p.global.t.xyz;
  if (!(pw.z > 1e-4)) return;
  const float sqrt_lambda = p.sqrt_alpha * p.sqrt_kappa * p.camera.intrinsics.x / pw.z;
  const float r = p.sqrt_alpha * p.sqrt_alpha * len / (2.0 * sqrt_lambda);
  write_row(k, r, 0.0, sqrt_lambda * g / len, p.global.q, x, y, ids, w);
}
