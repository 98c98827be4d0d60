#version 460
// Render loss, backward: per surfel that wins its bucket, dL/du over the pixels of its 5 x 5
// neighbourhood that blend it (depth within the window of the pixel's nearest), with dL/dR(q)
// from render_adjoint and dR(q)/du = (w / W(q)) (g - R(q)) (q - u) / sigma^2; then dL/dx
// through the projection. Unscaled: the host divides by the scored count N.
// CPU reference: render_loss_reference.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "render_loss.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Colours { vec4 colours[]; };  // rgb
layout(set = 0, binding = 2, std430) readonly buffer Buckets { uint buckets[]; };
layout(set = 0, binding = 3, rgba32f) uniform readonly image2D adjoint;  // R W zmin dR
layout(set = 0, binding = 4, std430) writeonly buffer Grad { vec4 grad[]; };  // dL/dx, |dL/du|

layout(push_constant) uniform Push { RenderLossParams p; };

void main() {
  const uint s = gl_GlobalInvocationID.x;
  if (s >= p.surfel_count) return;
  const vec4 K = p.camera.intrinsics;
  const int W = int(p.camera.width), H = int(p.camera.height);
  const vec3 x = positions[s].xyz;
  vec2 gu = vec2(0.0);
  if (x.z > 1e-4) {
    const vec2 u = rl_project(K, x);
    const ivec2 b = ivec2(round(u));
    if (b.x >= 0 && b.y >= 0 && b.x < W && b.y < H && buckets[b.y * W + b.x] == s) {
      const float g = rl_grey(colours[s]);
      for (int dy = -RL_BUCKET_RADIUS; dy <= RL_BUCKET_RADIUS; ++dy)
        for (int dx = -RL_BUCKET_RADIUS; dx <= RL_BUCKET_RADIUS; ++dx) {
          const ivec2 q = b + ivec2(dx, dy);
          if (q.x < 0 || q.y < 0 || q.x >= W || q.y >= H) continue;
          const vec4 px = imageLoad(adjoint, q);  // R, sum of w, nearest depth, dL/dR
          if (px.w == 0.0 || px.y <= 0.0 || x.z > px.z + p.depth_window_m) continue;
          const vec2 d = vec2(q) - u;
          // dR/du = (g - R) (dw/du) / W, with dw/du = w d / sigma^2
          gu += px.w * (rl_weight(d, p.sigma_px) / px.y) * (g - px.x) * d /
                (p.sigma_px * p.sigma_px);
        }
    }
  }
  const vec3 gx = x.z > 1e-4 ? vec3(gu.x * K.x / x.z, gu.y * K.y / x.z,
                                    -(gu.x * K.x * x.x + gu.y * K.y * x.y) / (x.z * x.z))
                             : vec3(0.0);
  grad[s] = vec4(gx, length(gu));
}
