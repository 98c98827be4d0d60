#version 460
// One jump-flood pass (Rong and Tan; REFERENCE.md section 4) over 4 classes at once: every
// pixel looks at the 3x3 pixels `step` apart (itself in the middle) and keeps, per channel
// (class), the seed nearest to it (squared Euclidean distance; ties keep the earlier candidate
// in row-major offset order, so the result is exact and reproducible). Sequence 1+JFA: step 1,
// then N/2, N/4, ..., 1. CPU reference: jump_flood_reference in tracker/src/semantic_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "semantics.glsl"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, rgba32ui) uniform readonly uimage2D src;
layout(set = 0, binding = 1, rgba32ui) uniform writeonly uimage2D dst;

layout(push_constant) uniform Push { JumpFloodParams p; };

void main() {
  const ivec2 pix = ivec2(gl_GlobalInvocationID.xy);
  if (pix.x >= int(p.width) || pix.y >= int(p.height)) return;
  uvec4 best = uvec4(NO_SEED);
  ivec4 best_d = ivec4(0x7fffffff);
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const ivec2 q = pix + p.step * ivec2(dx, dy);
      if (q.x < 0 || q.y < 0 || q.x >= int(p.width) || q.y >= int(p.height)) continue;
      const uvec4 cand = imageLoad(src, q);
      for (int c = 0; c < 4; ++c) {
        if (cand[c] == NO_SEED) continue;
        const ivec2 e = unpack_pixel(cand[c]) - pix;
        const int d = e.x * e.x + e.y * e.y;
        if (d < best_d[c]) {
          best_d[c] = d;
          best[c] = cand[c];
        }
      }
    }
  imageStore(dst, pix, best);
}
