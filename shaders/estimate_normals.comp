#version 460
// Point map -> normal map, as in the paper (sec. III-B): the normalised sum of the cross products
// of consecutive vectors to the 8 neighbours, oriented towards the camera. Invalid where the
// centre or any neighbour is invalid, at the image border, or where the sum vanishes; with
// max_depth_jump_m > 0 also where a neighbour's depth differs by more (depth edges, flying pixels).
// The neighbours sit radius_px pixels away: at 1 px a sensor's depth noise dominates the cross
// products (0.3 mm of noise over 0.13 mm pixels at 10 cm), a wider ring averages it down.
// CPU reference: tracker/src/preprocess_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D points;
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D normals;  // unit xyz, w = valid

layout(push_constant) uniform Push {
  EstimateNormalsParams p;
};

// Neighbours in counter-clockwise order around the centre (image axes: x right, y down).
const ivec2 ring[8] = ivec2[8](ivec2(1, 0), ivec2(1, -1), ivec2(0, -1), ivec2(-1, -1), ivec2(-1, 0),
                               ivec2(-1, 1), ivec2(0, 1), ivec2(1, 1));

void main() {
  const ivec2 pix = ivec2(gl_GlobalInvocationID.xy);
  if (pix.x >= int(p.width) || pix.y >= int(p.height)) return;
  vec4 result = vec4(0.0);
  const vec4 c = imageLoad(points, pix);
  const int r = int(max(p.radius_px, 1u));
  if (c.w > 0.5 && pix.x >= r && pix.y >= r && pix.x + r < int(p.width) &&
      pix.y + r < int(p.height)) {
    vec3 d[8];
    bool all_valid = true;
    for (int k = 0; k < 8; ++k) {
      const vec4 q = imageLoad(points, pix + r * ring[k]);
      all_valid = all_valid && q.w > 0.5 &&
                  (p.max_depth_jump_m <= 0.0 || abs(q.z - c.z) <= p.max_depth_jump_m);
      d[k] = q.xyz - c.xyz;
    }
    if (all_valid) {
      vec3 sum = vec3(0.0);
      for (int k = 0; k < 8; ++k) sum += cross(d[k], d[(k + 1) % 8]);
      const float len = length(sum);
      if (len > 1e-20) {
        vec3 n = sum / len;
        if (dot(n, c.xyz) > 0.0) n = -n;  // face the camera at the origin
        result = vec4(n, 1.0);
      }
    }
  }
  imageStore(normals, pix, result);
}
