#version 460
// Render loss, SSIM: per pixel, from the window sums mu0 = (mu_x, mu_y, E[x^2], E[y^2]) and
// mu1 = (E[xy], rendered fraction), SSIM and, where the pixel is scored (window inside the image
// and rendered), its loss ((1 - S) / 2)^2 into per-workgroup partials (sum, count) and the
// adjoint coefficients with dL/dS = -(1 - S) / 2 (the host divides by the count N):
// coef0 = (dL/dmu_y, dL/dsigma_y^2, dL/dsigma_y^2 mu_y, dL/dsigma_xy), coef1.x =
// dL/dsigma_xy mu_x. CPU reference: render_loss_reference.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D mu0;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D mu1;
layout(set = 0, binding = 2, rgba32f) uniform writeonly image2D coef0;
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D coef1;
layout(set = 0, binding = 4, std430) writeonly buffer Ssim { float ssim[]; };
layout(set = 0, binding = 5, std430) writeonly buffer Partials { float partials[]; };

layout(push_constant) uniform Push { RenderLossParams p; };

#define REDUCE_WIDTH 2
#define REDUCE_OUTPUT partials
#include "reduce.glsl"

void main() {
  const ivec2 q = ivec2(gl_GlobalInvocationID.xy);
  const int W = int(p.camera.width), H = int(p.camera.height), r = p.window_radius;
  float acc[REDUCE_WIDTH];
  acc[0] = 0.0;
  acc[1] = 0.0;
  if (q.x < W && q.y < H) {
    const uint i = uint(q.y * W + q.x);
    vec4 c0 = vec4(0.0), c1 = vec4(0.0);
    float S = 0.0;
    const vec4 a = imageLoad(mu0, q), b = imageLoad(mu1, q);
    if (q.x >= r && q.y >= r && q.x < W - r && q.y < H - r && b.y >= 1.0 - 1e-4) {
      const float mx = a.x, my = a.y;
      const float vx = a.z - mx * mx, vy = a.w - my * my, cxy = b.x - mx * my;
      const float n1 = 2.0 * mx * my + p.c1, n2 = 2.0 * cxy + p.c2;
      const float d1 = mx * mx + my * my + p.c1, d2 = vx + vy + p.c2;
      S = n1 * n2 / (d1 * d2);
      const float dS = -0.5 * (1.0 - S);
      const float A = dS * (2.0 * mx * n2 / (d1 * d2) - S * 2.0 * my / d1);
      const float B = dS * (-S / d2);
      const float C = dS * (2.0 * n1 / (d1 * d2));
      c0 = vec4(A, B, B * my, C);
      c1 = vec4(C * mx, 0.0, 0.0, 0.0);
      acc[0] = 0.25 * (1.0 - S) * (1.0 - S);
      acc[1] = 1.0;
    }
    imageStore(coef0, q, c0);
    imageStore(coef1, q, c1);
    ssim[i] = S;
  }
  reduce_workgroup(acc, gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x);
}
