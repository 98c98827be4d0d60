#version 460
// Jump-flood seeds for the morphing loss (REFERENCE.md section 4), with the flood's first 1-step
// pass of 1+JFA done here: a pixel q is a seed of its class c when a 4-neighbour inside the
// image has another class (the image edge is not a boundary) and c is held in this image
// (class_slots: slot s of c with s / 4 = group, channel s % 4). Each pixel keeps, per channel,
// the nearest seed among the 3x3 pixels around it (clamped to the image, ties to the earlier
// offset in row-major order), exactly what jump_flood.comp at step 1 would make of the seeds:
// one dispatch and one image less than seeds then a pass. CPU reference:
// jump_flood_pass_reference(class_boundaries_reference(...), 1) in
// tracker/src/nearest_boundary_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "semantics.glsl"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, std430) readonly buffer Labels { uint labels[]; };
layout(set = 0, binding = 1, rgba32ui) uniform writeonly uimage2D seeds;

layout(push_constant) uniform Push { BoundaryParams p; };

// Outside the image: no label (the image edge is not a boundary).
const uint OUTSIDE = 0xfffffffeu;

void main() {
  const ivec2 pix = ivec2(gl_GlobalInvocationID.xy);
  if (pix.x >= int(p.width) || pix.y >= int(p.height)) return;
  const ivec2 last = ivec2(int(p.width) - 1, int(p.height) - 1);
  // The 5x5 labels around pix, each read once (the corners are not needed): the 3x3 candidates
  // and their 4-neighbours. Reading them per candidate cost as much as a separate pass.
  uint L[5][5];
  [[unroll]] for (int j = 0; j < 5; ++j)
    [[unroll]] for (int i = 0; i < 5; ++i) {
      L[j][i] = OUTSIDE;
      if ((i == 0 || i == 4) && (j == 0 || j == 4)) continue;
      const ivec2 r = pix + ivec2(i - 2, j - 2);
      const ivec2 q = clamp(r, ivec2(0), last);
      const uint l = labels[uint(q.y) * p.width + uint(q.x)];
      L[j][i] = r == q ? l : OUTSIDE;
    }
  // The seed (packed position) and its channel at each of the 3x3 pixels inside the image.
  uint seed[3][3];
  uint channel[3][3];
  [[unroll]] for (int j = 1; j <= 3; ++j)
    [[unroll]] for (int i = 1; i <= 3; ++i) {
      const uint c = L[j][i];
      const uint slot = c < 8u ? (p.class_slots >> (4u * c)) & 0xfu : 0xfu;
      const bool boundary = (L[j][i - 1] != c && L[j][i - 1] != OUTSIDE) ||
                            (L[j][i + 1] != c && L[j][i + 1] != OUTSIDE) ||
                            (L[j - 1][i] != c && L[j - 1][i] != OUTSIDE) ||
                            (L[j + 1][i] != c && L[j + 1][i] != OUTSIDE);
      const bool held = c != OUTSIDE && slot != 0xfu && slot / 4u == p.group;
      seed[j - 1][i - 1] = boundary && held ? pack_pixel(pix + ivec2(i - 2, j - 2)) : NO_SEED;
      channel[j - 1][i - 1] = slot % 4u;
    }
  // As jump_flood.comp at step 1: the 3x3 offsets clamped to the image, in row-major order.
  uvec4 best = uvec4(NO_SEED);
  uvec4 best_d = uvec4(0xffffffffu);
  [[unroll]] for (int dy = -1; dy <= 1; ++dy)
    [[unroll]] for (int dx = -1; dx <= 1; ++dx) {
      // Clamping moves an offset that leaves the image to 0 on that axis (static indices only:
      // a dynamically indexed array would go to memory).
      const bool in_x = pix.x + dx >= 0 && pix.x + dx <= last.x;
      const bool in_y = pix.y + dy >= 0 && pix.y + dy <= last.y;
      const uint cand = in_x ? (in_y ? seed[dy + 1][dx + 1] : seed[1][dx + 1])
                             : (in_y ? seed[dy + 1][1] : seed[1][1]);
      if (cand == NO_SEED) continue;
      const int ex = in_x ? dx : 0, ey = in_y ? dy : 0;
      const uint d = uint(ex * ex + ey * ey);
      const uint k = in_x ? (in_y ? channel[dy + 1][dx + 1] : channel[1][dx + 1])
                          : (in_y ? channel[dy + 1][1] : channel[1][1]);
      if (d < best_d[k]) {
        best_d[k] = d;
        best[k] = cand;
      }
    }
  imageStore(seeds, pix, best);
}
