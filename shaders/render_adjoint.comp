#version 460
// Render loss, backward, per pixel: dL/dR(q) = (G*A)(q) + 2 R(q) (G*B)(q) - 2 (G*(B mu_y))(q) +
// x(q) (G*C)(q) - (G*(C mu_x))(q) from the blurred SSIM adjoint coefficients g0 = G*(A, B, B mu_y,
// C) and g1.x = G*(C mu_x) (unscaled by 1/N), packed with the pixel's blend for render_grad:
// (R, sum of w, nearest depth, dL/dR). CPU reference: render_loss_reference.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D pixel;  // R W zmin m
layout(set = 0, binding = 1, std430) readonly buffer Image { float image[]; };
layout(set = 0, binding = 2, rgba32f) uniform readonly image2D g0;
layout(set = 0, binding = 3, rgba32f) uniform readonly image2D g1;
layout(set = 0, binding = 4, rgba32f) uniform writeonly image2D adjoint;

layout(push_constant) uniform Push { RenderLossParams p; };

void main() {
  const ivec2 q = ivec2(gl_GlobalInvocationID.xy);
  const int W = int(p.camera.width), H = int(p.camera.height);
  if (q.x >= W || q.y >= H) return;
  const uint i = uint(q.y * W + q.x);
  const vec4 px = imageLoad(pixel, q), a = imageLoad(g0, q);
  const float dR =
      px.y > 0.0 ? a.x + 2.0 * px.x * a.y - 2.0 * a.z + image[i] * a.w - imageLoad(g1, q).x : 0.0;
  imageStore(adjoint, q, vec4(px.x, px.y, px.z, dR));
}
