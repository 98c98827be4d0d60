#version 460
// Render loss, forward: the differentiable splat rendering. Every pixel blends the bucket
// surfels (fusion_index_map of the warped surfels, laid out by render_buckets) of its 5 x 5
// neighbourhood whose depth is
// within depth_window_m of the nearest of them, weighted by exp(-|p - u|^2 / (2 sigma^2)), and
// writes the SSIM statistics' inputs. CPU reference: render_loss_reference
// (tracker/src/render_loss_reference.cpp).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "render_loss.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D bucket_surfels;
layout(set = 0, binding = 1, std430) readonly buffer Image { float image[]; };  // input, grey
layout(set = 0, binding = 2, rgba32f) uniform writeonly image2D stats0;  // x y x2 y2
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D stats1;  // xy m 0 0
layout(set = 0, binding = 4, rgba32f) uniform writeonly image2D pixel;  // R W zmin m

layout(push_constant) uniform Push { RenderLossParams p; };

void main() {
  const ivec2 q = ivec2(gl_GlobalInvocationID.xy);
  const int W = int(p.camera.width), H = int(p.camera.height);
  if (q.x >= W || q.y >= H) return;
  // The neighbourhood's bucket surfels (u, v, z, grey; z < 0: none), read once.
  vec4 c[25];
  float zmin = 1e30;
  for (int dy = -RL_BUCKET_RADIUS; dy <= RL_BUCKET_RADIUS; ++dy)
    for (int dx = -RL_BUCKET_RADIUS; dx <= RL_BUCKET_RADIUS; ++dx) {
      const ivec2 b = q + ivec2(dx, dy);
      const int k = (dy + RL_BUCKET_RADIUS) * 5 + dx + RL_BUCKET_RADIUS;
      c[k] = vec4(0.0, 0.0, -1.0, 0.0);
      if (b.x < 0 || b.y < 0 || b.x >= W || b.y >= H) continue;
      c[k] = imageLoad(bucket_surfels, b);
      if (c[k].z >= 0.0) zmin = min(zmin, c[k].z);
    }
  float ws = 0.0, yv = 0.0;
  for (int k = 0; k < 25; ++k) {
    if (c[k].z < 0.0 || c[k].z > zmin + p.depth_window_m) continue;
    const float w = rl_weight(vec2(q) - c[k].xy, p.sigma_px);
    ws += w;
    yv += w * c[k].w;
  }
  const uint i = uint(q.y * W + q.x);
  const float y = ws > 0.0 ? yv / ws : 0.0;
  const float m = ws > 0.0 ? 1.0 : 0.0;
  const float x = image[i];
  imageStore(stats0, q, vec4(x, y, x * x, y * y));
  imageStore(stats1, q, vec4(x * y, m, 0.0, 0.0));
  imageStore(pixel, q, vec4(y, ws, zmin, m));
}
