#version 460
// One separable pass of the SSIM window: out = the normalised 1-D Gaussian (radius r, sigma; its
// taps from the host, computed in double) along x (direction 0) or y (1), zero outside the
// image, over two vec4 images at once; two passes give the normalised 2-D window sums of the render loss. CPU reference: window sums in
// render_loss_reference (tracker/src/render_loss_reference.cpp).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D in0;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D in1;
layout(set = 0, binding = 2, rgba32f) uniform writeonly image2D out0;
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D out1;
layout(set = 0, binding = 4, std430) readonly buffer Taps { float taps[]; };  // 2 r + 1, sum 1

layout(push_constant) uniform Push { RenderLossParams p; };

void main() {
  const ivec2 q = ivec2(gl_GlobalInvocationID.xy);
  const int W = int(p.camera.width), H = int(p.camera.height);
  if (q.x >= W || q.y >= H) return;
  const int r = p.window_radius;
  vec4 a = vec4(0.0), b = vec4(0.0);
  const ivec2 step = p.direction == 0u ? ivec2(1, 0) : ivec2(0, 1);
  for (int k = -r; k <= r; ++k) {
    const ivec2 t = q + k * step;
    if (t.x < 0 || t.y < 0 || t.x >= W || t.y >= H) continue;
    const float g = taps[k + r];
    a += g * imageLoad(in0, t);
    b += g * imageLoad(in1, t);
  }
  imageStore(out0, q, a);
  imageStore(out1, q, b);
}
