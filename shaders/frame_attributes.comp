#version 460
// Per-pixel validity, surfel radius and confidence (REFERENCE.md section 2): a pixel is valid when
// it has a point and a normal, lies outside the border band and is not excluded (tool class or
// tool mask). radius = z / (sqrt(2) f clamp(|n_z|, 0.26, 1)); confidence = exp(-(x^2 + y^2) /
// (2 0.6^2)) with x, y the pixel position normalised to [-1, 1]. Invalid pixels get w = 0 in
// points and normals. CPU reference: tracker/src/preprocess_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, rgba32f) uniform image2D points;
layout(set = 0, binding = 1, rgba32f) uniform image2D normals;
layout(set = 0, binding = 2, std430) readonly buffer Excluded { uint excluded[]; };  // 1 = exclude
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D attributes;  // radius, confidence

layout(push_constant) uniform Push { FrameAttributesParams p; };

void main() {
  const ivec2 pix = ivec2(gl_GlobalInvocationID.xy);
  if (pix.x >= int(p.width) || pix.y >= int(p.height)) return;
  const vec4 point = imageLoad(points, pix);
  const vec4 normal = imageLoad(normals, pix);
  const int b = int(p.border_px);
  const bool inside = pix.x >= b && pix.y >= b && pix.x < int(p.width) - b && pix.y < int(p.height) - b;
  const bool valid = point.w > 0.5 && normal.w > 0.5 && inside && excluded[pix.y * int(p.width) + pix.x] == 0u;
  vec4 attr = vec4(0.0);
  if (valid) {
    attr.x = point.z / (sqrt(2.0) * p.focal_px * clamp(abs(normal.z), 0.26, 1.0));
    const float xn = 2.0 * float(pix.x) / float(max(p.width, 2u) - 1u) - 1.0;
    const float yn = 2.0 * float(pix.y) / float(max(p.height, 2u) - 1u) - 1.0;
    attr.y = exp(-(xn * xn + yn * yn) / (2.0 * 0.6 * 0.6));
  } else {
    imageStore(points, pix, vec4(0.0));
    imageStore(normals, pix, vec4(0.0));
  }
  imageStore(attributes, pix, attr);
}
