#version 460
// One jump-flood pass (Rong and Tan; REFERENCE.md section 4) over 4 classes at once: every
// pixel looks at the 3x3 pixels `step` apart (itself in the middle) and keeps, per channel
// (class), the seed nearest to it (squared Euclidean distance; ties keep the earlier candidate
// in row-major offset order, so the result is exact and reproducible). Sequence 1+JFA: step 1,
// then N/2, N/4, ..., 1 (N = a power of two beyond the distances needed). The 4 channels are
// compared as vectors (measured: within 10 % of a per-channel loop on lavapipe).
// CPU reference: jump_flood_pass_reference in tracker/src/semantic_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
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
  uvec4 best_d = uvec4(0xffffffffu);
  [[unroll]] for (int dy = -1; dy <= 1; ++dy)
    [[unroll]] for (int dx = -1; dx <= 1; ++dx) {
      // Clamped to the image: an edge texel seen twice changes nothing but tie order.
      const ivec2 q = clamp(pix + p.step * ivec2(dx, dy), ivec2(0), ivec2(int(p.width) - 1, int(p.height) - 1));
      const uvec4 cand = imageLoad(src, q);
      // Seeds are inside the image, so |dx|, |dy| < 65536 and d fits in 32 bits unsigned.
      const ivec4 ex = ivec4(cand & 0xffffu) - pix.x;
      const ivec4 ey = ivec4(cand >> 16) - pix.y;
      const uvec4 d = uvec4(ex * ex) + uvec4(ey * ey);
      const bvec4 better = bvec4(uvec4(lessThan(d, best_d)) & uvec4(notEqual(cand, uvec4(NO_SEED))));
      best_d = mix(best_d, d, better);
      best = mix(best, cand, better);
    }
  imageStore(dst, pix, best);
}
