#version 460
// Render loss, forward: the differentiable splat rendering. Every pixel blends the bucket
// surfels (fusion_index_map of the warped surfels) of its 5 x 5 neighbourhood whose depth is
// within depth_window_m of the nearest of them, weighted by exp(-|p - u|^2 / (2 sigma^2)), and
// writes the SSIM statistics' inputs. CPU reference: render_loss_reference
// (tracker/src/render_loss_reference.cpp).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "render_loss.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Grey { float grey[]; };  // per surfel
layout(set = 0, binding = 2, std430) readonly buffer Buckets { uint buckets[]; };
layout(set = 0, binding = 3, std430) readonly buffer Image { float image[]; };  // input, grey
layout(set = 0, binding = 4, std430) writeonly buffer Stats0 { vec4 stats0[]; };  // x y x2 y2
layout(set = 0, binding = 5, std430) writeonly buffer Stats1 { vec4 stats1[]; };  // xy m 0 0
layout(set = 0, binding = 6, std430) writeonly buffer Pixel { vec4 pixel[]; };    // R W zmin m

layout(push_constant) uniform Push { RenderLossParams p; };

void main() {
  const ivec2 q = ivec2(gl_GlobalInvocationID.xy);
  const int W = int(p.camera.width), H = int(p.camera.height);
  if (q.x >= W || q.y >= H) return;
  const vec4 K = p.camera.intrinsics;
  float zmin = 1e30;
  for (int dy = -RL_BUCKET_RADIUS; dy <= RL_BUCKET_RADIUS; ++dy)
    for (int dx = -RL_BUCKET_RADIUS; dx <= RL_BUCKET_RADIUS; ++dx) {
      const ivec2 b = q + ivec2(dx, dy);
      if (b.x < 0 || b.y < 0 || b.x >= W || b.y >= H) continue;
      const uint s = buckets[b.y * W + b.x];
      if (s != 0xffffffffu) zmin = min(zmin, positions[s].z);
    }
  float ws = 0.0, yv = 0.0;
  const float s2 = 2.0 * p.sigma_px * p.sigma_px;
  for (int dy = -RL_BUCKET_RADIUS; dy <= RL_BUCKET_RADIUS; ++dy)
    for (int dx = -RL_BUCKET_RADIUS; dx <= RL_BUCKET_RADIUS; ++dx) {
      const ivec2 b = q + ivec2(dx, dy);
      if (b.x < 0 || b.y < 0 || b.x >= W || b.y >= H) continue;
      const uint s = buckets[b.y * W + b.x];
      if (s == 0xffffffffu || positions[s].z > zmin + p.depth_window_m) continue;
      const vec2 d = vec2(q) - rl_project(K, positions[s].xyz);
      const float w = exp(-dot(d, d) / s2);
      ws += w;
      yv += w * grey[s];
    }
  const uint i = uint(q.y * W + q.x);
  const float y = ws > 0.0 ? yv / ws : 0.0;
  const float m = ws > 0.0 ? 1.0 : 0.0;
  const float x = image[i];
  stats0[i] = vec4(x, y, x * x, y * y);
  stats1[i] = vec4(x * y, m, 0.0, 0.0);
  pixel[i] = vec4(y, ws, zmin, m);
}
