#version 460
// Splat rendering, shading: per pixel, from the surfel splat_depth chose: its colour, a semantic
// colour (the palette entry of its label, shaded by the angle to the viewer), its normal and the
// depth in the rendering camera, label, confidence and radius. Misses are all zero. With
// colour_only (the flow term's reference image) only the colour and attributes (label, 0, 0, 1)
// are written: half the loads and stores (lavapipe's cost is per access).
// CPU reference: tracker/src/splat_reference.cpp (splat_render_reference).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "splat.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Normals { vec4 normals[]; };
layout(set = 0, binding = 2, std430) readonly buffer Colours { vec4 colours[]; };
layout(set = 0, binding = 3, std430) readonly buffer Scores { vec4 scores[]; };
layout(set = 0, binding = 4, std430) readonly buffer Palette { vec4 palette[]; };  // 9 entries
layout(set = 0, binding = 5, std430) readonly buffer DepthMap { uint depth_map[]; };
layout(set = 0, binding = 6, std430) readonly buffer IndexMap { uint index_map[]; };
layout(set = 0, binding = 7, std430) writeonly buffer OutColour { vec4 out_colour[]; };
layout(set = 0, binding = 8, std430) writeonly buffer OutSemantic { vec4 out_semantic[]; };
layout(set = 0, binding = 9, std430) writeonly buffer OutNormalDepth { vec4 out_normal_depth[]; };
layout(set = 0, binding = 10, std430) writeonly buffer OutAttributes { vec4 out_attributes[]; };

layout(push_constant) uniform Push { SplatShadeParams p; };

void main() {
  const uvec2 pix = gl_GlobalInvocationID.xy;
  if (pix.x >= p.camera.width || pix.y >= p.camera.height) return;
  const uint i = pix.y * p.camera.width + pix.x;
  const uint s = index_map[i];
  if (s == 0xffffffffu) {
    out_colour[i] = vec4(0.0);
    out_attributes[i] = vec4(0.0);
    if (p.colour_only != 0u) return;
    out_semantic[i] = vec4(0.0);
    out_normal_depth[i] = vec4(0.0);
    return;
  }
  uint label = 255u;
  if (p.class_groups > 0u) {
    float best = -1.0;
    for (uint g = 0u; g < p.class_groups; ++g) {
      const vec4 v = scores[s * p.class_groups + g];
      for (uint k = 0u; k < 4u; ++k)
        if (v[k] > best) {
          best = v[k];
          label = 4u * g + k;
        }
    }
  }
  out_colour[i] = vec4(colours[s].rgb, 1.0);
  if (p.colour_only != 0u) {
    out_attributes[i] = vec4(float(label), 0.0, 0.0, 1.0);
    return;
  }
  const vec4 K = p.camera.intrinsics;
  const float z = uintBitsToFloat(depth_map[i]);
  vec3 n = normalize(view_direction(p.view_row0, p.view_row1, p.view_row2, normals[s].xyz));
  const vec3 ray = normalize(vec3((float(pix.x) - K.z) / K.x, (float(pix.y) - K.w) / K.y, 1.0));
  if (dot(n, ray) > 0.0) n = -n;  // the side facing the viewer
  const vec3 base = palette[min(label, 8u)].rgb;
  const float light = 0.35 + 0.65 * abs(dot(n, ray));  // a headlight, like an endoscope's
  out_semantic[i] = vec4(base * light, 1.0);
  out_normal_depth[i] = vec4(n, z);
  out_attributes[i] = vec4(float(label), normals[s].w, positions[s].w, 1.0);
}
