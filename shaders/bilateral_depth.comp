#version 460
// Edge-preserving smoothing of the depth map before points and normals (as in KinectFusion):
// each valid pixel becomes the average of the valid pixels within radius_px, weighted by
// exp(-d^2 / (2 sigma_s^2)) exp(-(z - z0)^2 / (2 sigma_r^2)). Missing depth (<= 0, non-finite)
// stays missing and does not contribute. CPU reference: tracker/src/preprocess_reference.cpp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_2D

layout(set = 0, binding = 0, std430) readonly buffer Depth { float depth_in[]; };
layout(set = 0, binding = 1, std430) writeonly buffer Filtered { float depth_out[]; };

layout(push_constant) uniform Push { BilateralParams p; };

bool valid_depth(float z) { return z > 0.0 && z < 1e30; }

void main() {
  const ivec2 pix = ivec2(gl_GlobalInvocationID.xy);
  if (pix.x >= int(p.width) || pix.y >= int(p.height)) return;
  const int i = pix.y * int(p.width) + pix.x;
  const float z0 = depth_in[i];
  if (!valid_depth(z0)) {
    depth_out[i] = 0.0;
    return;
  }
  float sum = 0.0, weight = 0.0;
  for (int dy = -p.radius_px; dy <= p.radius_px; ++dy)
    for (int dx = -p.radius_px; dx <= p.radius_px; ++dx) {
      const ivec2 q = pix + ivec2(dx, dy);
      if (q.x < 0 || q.y < 0 || q.x >= int(p.width) || q.y >= int(p.height)) continue;
      const float z = depth_in[q.y * int(p.width) + q.x];
      if (!valid_depth(z)) continue;
      const float w = exp(-float(dx * dx + dy * dy) * p.inv_two_sigma_space_sq - (z - z0) * (z - z0) * p.inv_two_sigma_range_sq);
      sum += w * z;
      weight += w;
    }
  depth_out[i] = sum / weight;
}
