#version 460
// fusion_compact_surfels: the surfels fusion keeps (all but those unseen for more than
// unseen_frames_before_delete frames whose confidence is still below stable_confidence), copied
// in order into the output buffers; the indices of the deleted ones, in order, into `deleted`.
// offsets: run_count + 1 uints (the number kept at [run_count]). Passes: fusion_compact.glsl.
// CPU reference: tracker/src/fusion_compact_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "fusion_compact.glsl"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Normals { vec4 normals[]; };  // w: confidence
layout(set = 0, binding = 2, std430) readonly buffer Colours { vec4 colours[]; };  // w: last seen
layout(set = 0, binding = 3, std430) readonly buffer NodeIds { uvec4 node_ids[]; };
layout(set = 0, binding = 4, std430) readonly buffer Weights { vec4 weights[]; };
layout(set = 0, binding = 5, std430) readonly buffer Scores { vec4 scores[]; };
layout(set = 0, binding = 6, std430) writeonly buffer OutPositions { vec4 out_positions[]; };
layout(set = 0, binding = 7, std430) writeonly buffer OutNormals { vec4 out_normals[]; };
layout(set = 0, binding = 8, std430) writeonly buffer OutColours { vec4 out_colours[]; };
layout(set = 0, binding = 9, std430) writeonly buffer OutNodeIds { uvec4 out_node_ids[]; };
layout(set = 0, binding = 10, std430) writeonly buffer OutWeights { vec4 out_weights[]; };
layout(set = 0, binding = 11, std430) writeonly buffer OutScores { vec4 out_scores[]; };
layout(set = 0, binding = 12, std430) buffer Offsets { uint offsets[]; };
layout(set = 0, binding = 13, std430) writeonly buffer Deleted { uint deleted[]; };

layout(push_constant) uniform Push { CompactParams p; };

bool kept(uint s) {
  const bool stale = float(p.frame) - colours[s].w > p.unseen_frames_before_delete;
  return !(stale && normals[s].w < p.stable_confidence);
}

void main() {
  if (p.pass_index == 1u) {
    COMPACT_SCAN_COUNTS(offsets, 0u, p.run_count)
    return;
  }
  const uint run = gl_GlobalInvocationID.x;
  if (run >= p.run_count) return;
  const uint first = run * p.run_length, last = min(first + p.run_length, p.count);
  if (p.pass_index == 0u) {
    uint n = 0u;
    for (uint s = first; s < last; ++s) n += kept(s) ? 1u : 0u;
    offsets[run] = n;
    return;
  }
  uint to = offsets[run];  // surfels kept before this one
  for (uint s = first; s < last; ++s) {
    if (!kept(s)) {
      deleted[s - to] = s;
      continue;
    }
    out_positions[to] = positions[s];
    out_normals[to] = normals[s];
    out_colours[to] = colours[s];
    out_node_ids[to] = node_ids[s];
    out_weights[to] = weights[s];
    for (uint g = 0u; g < p.class_groups; ++g) out_scores[to * p.class_groups + g] = scores[s * p.class_groups + g];
    ++to;
  }
}
