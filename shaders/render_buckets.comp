#version 460
// Render loss, forward, first pass: per pixel, the bucket surfel's projected centre, depth and
// grey value (z < 0: no surfel), so render_soft reads its 5 x 5 neighbourhood as dense texels
// instead of gathering index then surfel per neighbour (docs/performance.md
// "Render loss"). CPU reference: render_loss_reference.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "render_loss.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Colours { vec4 colours[]; };
layout(set = 0, binding = 2, std430) readonly buffer Buckets { uint buckets[]; };
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D bucket_surfels;

layout(push_constant) uniform Push { RenderLossParams p; };

void main() {
  const ivec2 q = ivec2(gl_GlobalInvocationID.xy);
  const int W = int(p.camera.width), H = int(p.camera.height);
  if (q.x >= W || q.y >= H) return;
  const uint i = uint(q.y * W + q.x);
  const uint s = buckets[i];
  if (s == 0xffffffffu) {
    imageStore(bucket_surfels, q, vec4(0.0, 0.0, -1.0, 0.0));
    return;
  }
  const vec3 x = positions[s].xyz;
  imageStore(bucket_surfels, q, vec4(rl_project(p.camera.intrinsics, x), x.z, rl_grey(colours[s])));
}
