#version 460
// Jump-flood seeds for the morphing loss (REFERENCE.md section 4): for the 4 classes
// first_class .. first_class + 3, channel c of pixel p holds p itself (packed x | y << 16) when
// p has class first_class + c and a 4-neighbour inside the image of another class, else
// NO_SEED. The image edge is not a boundary. CPU reference: class_boundaries_reference in
// tracker/src/semantic_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "semantics.glsl"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, std430) readonly buffer Labels { uint labels[]; };
layout(set = 0, binding = 1, rgba32ui) uniform writeonly uimage2D seeds;

layout(push_constant) uniform Push { BoundaryParams p; };

uint label_at(ivec2 q) { return labels[uint(q.y) * p.width + uint(q.x)]; }

void main() {
  const ivec2 pix = ivec2(gl_GlobalInvocationID.xy);
  if (pix.x >= int(p.width) || pix.y >= int(p.height)) return;
  const uint c = label_at(pix);
  bool boundary = false;
  const ivec2 offsets[4] = ivec2[4](ivec2(-1, 0), ivec2(1, 0), ivec2(0, -1), ivec2(0, 1));
  for (int k = 0; k < 4; ++k) {
    const ivec2 q = pix + offsets[k];
    if (q.x >= 0 && q.y >= 0 && q.x < int(p.width) && q.y < int(p.height))
      boundary = boundary || label_at(q) != c;
  }
  uvec4 out_seed = uvec4(NO_SEED);
  if (boundary && c >= p.first_class && c < p.first_class + 4u && c < p.class_count)
    out_seed[c - p.first_class] = pack_pixel(pix);
  imageStore(seeds, pix, out_seed);
}
