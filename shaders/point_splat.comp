#version 460
// The flow term's reference image at the resolution DIS matches at (its finest level), from the
// surfels' centres instead of their discs: every surfel falls into the pixel its centre
// projects to (the surfels are in the tracking camera's frame). Per pixel the nearest centre is
// the front (nearest depth, then the lowest index: deterministic), and the grey of the pixel is
// the mean grey of the surfels within layer_depth_rel of the front depth. With about one surfel
// a frame pixel, that mean is the box filter of the model over the frame pixels the rendered
// pixel stands for, what DIS's own pyramid makes of a full-size rendering (INTER_AREA), where
// one disc a rendered pixel would alias. Sums are fixed point (grey * 65535, rounded) in 32-bit
// atomics: exact and order-free. Passes (all maps cleared first: front and index to
// 0xffffffff, sum and count to 0):
//   0 per surfel: atomicMin of the depth bits (positive floats order like their bits)
//   1 per surfel: at the front depth atomicMin of the index; in the layer add grey and 1
//   2 per pixel: out = (mean grey, front depth, label of the front surfel (255: none), 1), or 0
//     where no surfel fell
// CPU reference: point_splat_reference (tracker/src/point_splat_reference.cpp).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "semsuper/kernel_params.h"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer Colours { vec4 colours[]; };
layout(set = 0, binding = 2, std430) readonly buffer Scores { vec4 scores[]; };
layout(set = 0, binding = 3, std430) buffer Front { uint front[]; };
layout(set = 0, binding = 4, std430) buffer Index { uint index_map[]; };
layout(set = 0, binding = 5, std430) buffer Sum { uint grey_sum[]; };
layout(set = 0, binding = 6, std430) buffer Count { uint layer_count[]; };
layout(set = 0, binding = 7, std430) writeonly buffer Out { vec4 out_pixels[]; };

layout(push_constant) uniform Push { PointSplatParams p; };

// The pixel surfel s falls into, or -1; its depth in z.
int pixel_of(uint s, out float z) {
  const vec4 x = positions[s];
  z = x.z;
  if (!(x.z > p.near_m) || !(x.w > 0.0)) return -1;
  const vec4 K = p.camera.intrinsics;
  const ivec2 q = ivec2(round(vec2(K.x * x.x / x.z + K.z, K.y * x.y / x.z + K.w)));
  if (q.x < 0 || q.y < 0 || q.x >= int(p.camera.width) || q.y >= int(p.camera.height)) return -1;
  return q.y * int(p.camera.width) + q.x;
}

void main() {
  const uint k = gl_GlobalInvocationID.x;
  if (p.pass_index == 2u) {
    if (k >= p.camera.width * p.camera.height) return;
    const uint n = layer_count[k];
    if (n == 0u) {
      out_pixels[k] = vec4(0.0);
      return;
    }
    const uint s = index_map[k];
    uint label = 255u;
    float best = -1.0;
    for (uint g = 0u; g < p.class_groups; ++g) {
      const vec4 v = scores[s * p.class_groups + g];
      for (uint c = 0u; c < 4u; ++c)
        if (v[c] > best) {
          best = v[c];
          label = 4u * g + c;
        }
    }
    out_pixels[k] = vec4(float(grey_sum[k]) / (65535.0 * float(n)), uintBitsToFloat(front[k]),
                         float(label), 1.0);
    return;
  }
  if (k >= p.surfel_count) return;
  float z;
  const int i = pixel_of(k, z);
  if (i < 0) return;
  const uint bits = floatBitsToUint(z);
  if (p.pass_index == 0u) {
    atomicMin(front[i], bits);
    return;
  }
  const uint f = front[i];
  if (bits == f) atomicMin(index_map[i], k);
  if (z <= uintBitsToFloat(f) * (1.0 + p.layer_depth_rel)) {
    const vec3 c = colours[k].rgb;
    const float grey = clamp((c.r + c.g + c.b) * (1.0 / 3.0), 0.0, 1.0);
    atomicAdd(grey_sum[i], uint(grey * 65535.0 + 0.5));
    atomicAdd(layer_count[i], 1u);
  }
}
