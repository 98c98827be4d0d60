#version 460
// Render loss, backward: per surfel that wins its bucket, dL/du over the pixels of its 5 x 5
// neighbourhood that blend it (depth within the window of the pixel's nearest), with
// dL/dR(q) = (G*A)(q) + 2 R(q) (G*B)(q) - 2 (G*(B mu_y))(q) + x(q) (G*C)(q) - (G*(C mu_x))(q)
// from the blurred adjoint coefficients g0, g1, and dR(q)/du = (w / W(q)) (g - R(q)) (q - u) /
// sigma^2; then dL/dx through the projection. Unscaled: the host divides by the scored count N.
// CPU reference: render_loss_reference.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "render_loss.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Grey { float grey[]; };
layout(set = 0, binding = 2, std430) readonly buffer Buckets { uint buckets[]; };
layout(set = 0, binding = 3, std430) readonly buffer Image { float image[]; };
layout(set = 0, binding = 4, std430) readonly buffer Pixel { vec4 pixel[]; };  // R W zmin m
layout(set = 0, binding = 5, std430) readonly buffer G0 { vec4 g0[]; };
layout(set = 0, binding = 6, std430) readonly buffer G1 { vec4 g1[]; };
layout(set = 0, binding = 7, std430) writeonly buffer Grad { vec4 grad[]; };  // dL/dx, |dL/du|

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
      const float s2 = 2.0 * p.sigma_px * p.sigma_px;
      for (int dy = -RL_BUCKET_RADIUS; dy <= RL_BUCKET_RADIUS; ++dy)
        for (int dx = -RL_BUCKET_RADIUS; dx <= RL_BUCKET_RADIUS; ++dx) {
          const ivec2 q = b + ivec2(dx, dy);
          if (q.x < 0 || q.y < 0 || q.x >= W || q.y >= H) continue;
          const uint i = uint(q.y * W + q.x);
          const vec4 px = pixel[i];
          if (px.y <= 0.0 || x.z > px.z + p.depth_window_m) continue;
          const vec4 a = g0[i];
          const float dR = a.x + 2.0 * px.x * a.y - 2.0 * a.z + image[i] * a.w - g1[i].x;
          if (dR == 0.0) continue;
          const vec2 d = vec2(q) - u;
          const float w = exp(-dot(d, d) / s2);
          gu += dR * (w / px.y) * (grey[s] - px.x) * d * (2.0 / s2);
        }
    }
  }
  const vec3 gx = x.z > 1e-4 ? vec3(gu.x * K.x / x.z, gu.y * K.y / x.z,
                                    -(gu.x * K.x * x.x + gu.y * K.y * x.y) / (x.z * x.z))
                             : vec3(0.0);
  grad[s] = vec4(gx, length(gu));
}
