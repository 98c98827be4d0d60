#version 460
// Fusion of a frame into the surfels it sees (REFERENCE.md section 2): where a valid pixel's
// surfel (index map) is within merge_distance and its normal within the angle, the measurement
// is averaged in by confidence (position, normal renormalised, radius, colour unless keep_colour,
// semantic scores renormalised to sum 1; with same_label_only, only into a surfel of the
// measurement's label),
// confidence
// accumulates up to the cap and the surfel is marked seen. Each surfel projects to one pixel,
// so no two invocations write the same surfel. flags: 0 invalid pixel, 1 merged, 2 new surfel
// candidate (no surfel in the 3x3 neighbourhood), 3 neither. CPU reference:
// tracker/src/fusion_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "semantics.glsl"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D points;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D normals;
layout(set = 0, binding = 2, rgba32f) uniform readonly image2D attributes;  // radius, confidence
layout(set = 0, binding = 3, std430) readonly buffer Colours { vec4 colours[]; };  // frame rgb
layout(set = 0, binding = 4, std430) readonly buffer IndexMap { uint index_map[]; };
layout(set = 0, binding = 5, std430) buffer Positions { vec4 surfel_positions[]; };  // xyz, radius
layout(set = 0, binding = 6, std430) buffer Normals { vec4 surfel_normals[]; };  // xyz, confidence
layout(set = 0, binding = 7, std430) buffer SurfelColours { vec4 surfel_colours[]; };  // rgb, last seen
layout(set = 0, binding = 8, std430) writeonly buffer Flags { uint flags[]; };
layout(set = 0, binding = 9, std430) readonly buffer FrameScores { vec4 frame_scores[]; };  // per pixel
layout(set = 0, binding = 10, std430) buffer SurfelScores { vec4 surfel_scores[]; };

layout(push_constant) uniform Push { MergeParams p; };

void main() {
  const ivec2 pix = ivec2(gl_GlobalInvocationID.xy);
  if (pix.x >= int(p.width) || pix.y >= int(p.height)) return;
  const uint i = uint(pix.y) * p.width + uint(pix.x);
  const vec4 point = imageLoad(points, pix);
  if (point.w < 0.5) {
    flags[i] = 0u;
    return;
  }
  const uint s = index_map[i];
  if (s != 0xffffffffu) {
    const vec4 pos = surfel_positions[s];
    const vec4 nrm = surfel_normals[s];
    const vec3 n_new = imageLoad(normals, pix).xyz;
    const uint G = p.class_groups;
    bool same_label = true;
    if (p.same_label_only != 0u && G > 0u) {
      vec4 a[MAX_CLASS_GROUPS], b[MAX_CLASS_GROUPS];
      for (uint g = 0; g < MAX_CLASS_GROUPS; ++g) {
        a[g] = g < G ? surfel_scores[s * G + g] : vec4(0.0);
        b[g] = g < G ? frame_scores[i * G + g] : vec4(0.0);
      }
      same_label = argmax_class(a, G) == argmax_class(b, G);
    }
    if (same_label && length(pos.xyz - point.xyz) <= p.merge_distance_m && dot(nrm.xyz, n_new) >= p.merge_normal_cos) {
      const vec4 attr = imageLoad(attributes, pix);
      const float c = nrm.w, c_new = attr.y, total = c + c_new;
      surfel_positions[s] = vec4((c * pos.xyz + c_new * point.xyz) / total, (c * pos.w + c_new * attr.x) / total);
      surfel_normals[s] = vec4(normalize(c * nrm.xyz + c_new * n_new), min(total, p.confidence_cap));
      const vec3 rgb = p.keep_colour != 0u ? surfel_colours[s].rgb : (c * surfel_colours[s].rgb + c_new * colours[i].rgb) / total;
      surfel_colours[s] = vec4(rgb, float(p.frame));
      vec4 fused[MAX_CLASS_GROUPS];
      float sum = 0.0;
      for (uint g = 0; g < G; ++g) {
        fused[g] = (c * surfel_scores[s * G + g] + c_new * frame_scores[i * G + g]) / total;
        sum += dot(fused[g], vec4(1.0));
      }
      for (uint g = 0; g < G; ++g) surfel_scores[s * G + g] = fused[g] / max(sum, 1e-20);
      flags[i] = 1u;
      return;
    }
  }
  bool empty = true;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const ivec2 q = clamp(pix + ivec2(dx, dy), ivec2(0), ivec2(int(p.width) - 1, int(p.height) - 1));
      empty = empty && index_map[uint(q.y) * p.width + uint(q.x)] == 0xffffffffu;
    }
  flags[i] = empty ? 2u : 3u;
}
