#version 460
// Depth map (metres) -> camera-frame point map. CPU reference: tracker/src/preprocess_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, std430) readonly buffer Depth { float depth_m[]; };
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D points;  // xyz metres, w = valid

layout(push_constant) uniform Push { DepthToPointsParams p; };

void main() {
  const uvec2 pix = gl_GlobalInvocationID.xy;
  if (pix.x >= p.camera.width || pix.y >= p.camera.height) return;
  const float z = depth_m[pix.y * p.camera.width + pix.x];
  // NaN fails every comparison, +inf fails the upper bound: both end up invalid.
  const bool valid = z > 0.0 && z >= p.min_depth_m && z <= p.max_depth_m;
  const vec4 point = valid ? vec4(backproject(p.camera.intrinsics, vec2(pix), z), 1.0) : vec4(0.0);
  imageStore(points, ivec2(pix), point);
}
