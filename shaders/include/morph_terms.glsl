// The body of morph_terms.comp and morph_terms_many.comp (see node_tables.glsl).
// Semantic morphing terms (paper eq. 6, REFERENCE.md section 4) for a strided sample of surfels:
// warp, project to pixel q = round(pi(p~)); when the observed label at q is not the surfel's
// label y = argmax s_i (and q is neither excluded, e.g. under the tool, nor outside the image),
// take b = the nearest boundary pixel of class y at q (jump flood, held fixed within the
// iteration; the maps hold the classes present in the frame, in the slots of class_slots) and write two rows, one per image axis. The residual is the pixel offset
// pi(p~) - b converted to metres at the surfel's depth, r_u = (z / f_x)(u - b_u), so that the
// morph weight is comparable with the ICP weight (a deviation from the paper's pixels, see
// docs/method.md); its derivative with respect to p~ is (1, 0, -x/z) (the factor z / f held fixed).
// Few samples give terms, so rows are written compactly: a valid sample takes the next pair of
// rows from an atomic counter and writes its sample index in float [2] of both rows; the host
// sorts the pairs by sample index, so the result does not depend on the order (deterministic).
// A dead zone (squared pixels) ignores small offsets. A surfel more than max_behind_m behind
// the observed surface at q is taken as occluded (another layer lies on it), not misregistered,
// and gives no residual; so does one farther than max_offset_px from its region (a mislabelled
// surfel, e.g. made from a misclassified blob, not a misregistered one). With soft_labels, both rows are weighted by s_i(y) (1 - s_o(y)), the
// probability that the surfel is of class y and the pixel is not (1 for one-hot labels). Rows use icp_terms' 48-float layout,
// sample k writing rows 2k and 2k + 1. CPU reference: morph_terms_reference in
// tracker/src/semantic_reference.cpp (rows in sample order).
// Whether a sample is deep inside depends on the frame and the unwarped model only, not on the
// evaluation: the first evaluation of a frame marks the others (mark: candidates[k] = 1 for
// sample k) and the later ones visit only those (listed: candidates holds their indices), so
// they pay for a few thousand invocations instead of every sample (lavapipe's cost is per
// invocation even for one that returns at once).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "common.glsl"
#include "semsuper/kernel_params.h"
#include "warp.glsl"
#include "node_tables.glsl"
#include "semantics.glsl"

SS_LOCAL_SIZE_1D

layout(set = 0, binding = 0, std430) readonly buffer Positions { vec4 positions[]; };
layout(set = 0, binding = 1, std430) readonly buffer NodeIds { uvec4 node_ids[]; };
layout(set = 0, binding = 2, std430) readonly buffer Weights { vec4 weights[]; };
SS_NODE_TABLE(3, Nodes, EdNode, nodes)
SS_NODE_TABLE(4, Affine, EdAffine, affine)
layout(set = 0, binding = 5, std430) readonly buffer SurfelScores { vec4 surfel_scores[]; };
layout(set = 0, binding = 6, std430) readonly buffer Labels { uint labels[]; };
layout(set = 0, binding = 7, std430) readonly buffer Excluded { uint excluded[]; };
layout(set = 0, binding = 8, rgba32ui) uniform readonly uimage2D nearest0;  // classes 0-3
layout(set = 0, binding = 9, rgba32ui) uniform readonly uimage2D nearest1;  // classes 4-7
layout(set = 0, binding = 10, std430) writeonly buffer Rows { vec4 rows[]; };
layout(set = 0, binding = 11, std430) writeonly buffer Partials { float partials[]; };
layout(set = 0, binding = 12, rgba32f) uniform readonly image2D observed_points;
layout(set = 0, binding = 13, std430) readonly buffer FrameScores { vec4 frame_scores[]; };
layout(set = 0, binding = 14, std430) buffer RowCount { uint row_pairs; };  // zeroed by the host
layout(set = 0, binding = 15, std430) buffer Candidates { uint candidates[]; };

layout(push_constant) uniform Push { MorphParams p; };

#define REDUCE_WIDTH 2
#define REDUCE_OUTPUT partials
#include "reduce.glsl"
#include "jacobian_rows.glsl"

// The nearest boundary pixel of class `label` at q: the maps hold only the frame's classes, each
// in its slot (class_slots; an absent class has no boundary pixel).
uint nearest_seed(uint label, ivec2 q) {
  const uint slot = label < 8u ? (p.class_slots >> (4u * label)) & 0xfu : 0xfu;
  if (slot == 0xfu) return NO_SEED;
  return slot < 4u ? imageLoad(nearest0, q)[slot] : imageLoad(nearest1, q)[slot - 4u];
}

void main() {
  float acc[REDUCE_WIDTH];
  acc[0] = 0.0;
  acc[1] = 0.0;
  if (gl_GlobalInvocationID.x < p.row_count) {
    const uint sample_index = p.listed != 0u ? candidates[gl_GlobalInvocationID.x] : gl_GlobalInvocationID.x;
    const uint s = sample_index * p.stride;
    if (s < p.surfel_count) {
      const uint G = p.class_groups;
      vec4 si[MAX_CLASS_GROUPS];
      si[0] = vec4(0.0);
      si[1] = vec4(0.0);
      for (uint g = 0; g < G; ++g) si[g] = surfel_scores[s * G + g];
      const uint label = argmax_class(si, G);
      const vec3 x = positions[s].xyz;
      const vec4 K = p.camera.intrinsics;
      // Most surfels lie deep inside their region: where the unwarped surfel projects onto its
      // own class with no boundary of it within the map's reach, skip the warp (a step beyond
      // the reach in one frame is not followed; the next frame catches it).
      bool deep_inside = false;
      if (p.listed == 0u && x.z > 1e-4) {
        const ivec2 q0 = ivec2(round(vec2(K.x * x.x / x.z + K.z, K.y * x.y / x.z + K.w)));
        if (q0.x >= 0 && q0.y >= 0 && q0.x < int(p.camera.width) && q0.y < int(p.camera.height)) {
          const uint seed0 = nearest_seed(label, q0);
          deep_inside = seed0 == NO_SEED && labels[uint(q0.y) * p.camera.width + uint(q0.x)] == label;
        }
      }
      if (p.mark != 0u) candidates[sample_index] = deep_inside ? 0u : 1u;
      if (!deep_inside) {
      const uvec4 ids = node_ids[s];
      const vec4 w = weights[s];
      vec3 y = vec3(0.0);
      [[unroll]] for (int k = 0; k < 4; ++k) y += w[k] * affine_point(affine[ids[k]], x);
      const vec3 pw = quat_rotate(p.global.q, y) + p.global.t.xyz;
      if (pw.z > 1e-4) {
        const vec2 uv = vec2(K.x * pw.x / pw.z + K.z, K.y * pw.y / pw.z + K.w);
        const ivec2 q = ivec2(round(uv));
        if (q.x >= 0 && q.y >= 0 && q.x < int(p.camera.width) && q.y < int(p.camera.height)) {
          const uint i = uint(q.y) * p.camera.width + uint(q.x);
          const vec4 po = imageLoad(observed_points, q);
          const bool occluded = po.w > 0.5 && pw.z > po.z + p.max_behind_m;
          if (labels[i] != label && excluded[i] == 0u && !occluded) {
            const uint seed = nearest_seed(label, q);
            if (seed != NO_SEED) {
              const vec2 b = vec2(unpack_pixel(seed));
              // The region ends half a pixel beyond its boundary pixel's centre: aim there.
              const vec2 e = uv - b;
              const float len = length(e);
              const vec2 d = e * (max(len - p.edge_offset_px, 0.0) / max(len, 1e-6));
              if (dot(e, e) >= p.dead_zone_px2 && len > p.edge_offset_px && len <= p.max_offset_px) {
                // Soft labels: the term is right with probability s_i(y) (1 - s_o(y)).
                const float s_obs = label < 4u ? frame_scores[i * G][label] : frame_scores[i * G + 1u][label - 4u];
                const float s_own = si[label / 4u][label % 4u];
                const float sw = p.sqrt_weight * (p.soft_labels != 0u ? sqrt(max(s_own * (1.0 - s_obs), 0.0)) : 1.0);
                const float ru = sw * pw.z / K.x * d.x;
                const float rv = sw * pw.z / K.y * d.y;
                const uint row = 2 * atomicAdd(row_pairs, 1u);  // < 2 * row_count
                const float tag = uintBitsToFloat(sample_index);
                write_row(row, ru, tag, sw * vec3(1.0, 0.0, -pw.x / pw.z), p.global.q, x, y, ids, w);
                write_row(row + 1, rv, tag, sw * vec3(0.0, 1.0, -pw.y / pw.z), p.global.q, x, y, ids, w);
                acc[0] = ru * ru + rv * rv;
                acc[1] = 1.0;
              }
            }
          }
        }
      }
      }
    }
  }
  reduce_workgroup(acc, gl_WorkGroupID.x);
}
