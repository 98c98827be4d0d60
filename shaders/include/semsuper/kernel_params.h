// Push-constant blocks shared by the GLSL kernels and their C++ wrappers: one definition, read by
// both compilers, so the two sides cannot drift. Rules that keep the std430 (GLSL) and C++ layouts
// identical: only 4-byte scalars (float, int, uint) and vec4 / ivec4 / uvec4 members; every vec4
// member is marked SS_VEC_ALIGN (alignas(16) in C++); structs are padded to 16 bytes. Each C++
// wrapper static_asserts the size (Vulkan guarantees 128 bytes of push constants).
#ifndef SEMSUPER_KERNEL_PARAMS_H
#define SEMSUPER_KERNEL_PARAMS_H

#ifdef __cplusplus
#include <cstdint>
#include <glm/vec4.hpp>
namespace semsuper::gpu {
using uint = std::uint32_t;
using vec4 = glm::vec4;
#define SS_VEC_ALIGN alignas(16)
#else
#define SS_VEC_ALIGN
#endif

// Pinhole intrinsics and image size shared by the per-pixel kernels.
// intrinsics = (fx, fy, cx, cy) in pixels; pixel (u, v) has its centre at (u, v).
struct CameraParams {
  SS_VEC_ALIGN vec4 intrinsics;
  uint width;
  uint height;
  uint pad0;
  uint pad1;
};

// depth_to_points: depth (metres, row-major) -> camera-frame points, w = 1 valid / 0 invalid.
struct DepthToPointsParams {
  CameraParams camera;
  float min_depth_m;  // depths outside [min, max], non-finite or <= 0 are invalid
  float max_depth_m;
  uint pad0;
  uint pad1;
};

// bilateral_depth: edge-preserving smoothing of a depth map (metres, 0 = missing).
struct BilateralParams {
  uint width;
  uint height;
  int radius_px;
  float inv_two_sigma_space_sq;  // 1 / (2 sigma_s^2), sigma_s in pixels
  float inv_two_sigma_range_sq;  // 1 / (2 sigma_r^2), sigma_r in metres
  uint pad0;
  uint pad1;
  uint pad2;
};

// estimate_normals: points -> unit normals facing the camera, w = 1 valid / 0 invalid.
struct EstimateNormalsParams {
  uint width;
  uint height;
  float max_depth_jump_m;  // > 0: invalid where a neighbour's depth differs by more (edges)
  uint radius_px;          // the 8 neighbours sit this many pixels from the centre (>= 1)
};

// partial_sums: `row_count` rows of `width` floats -> one row of sums per workgroup.
struct PartialSumsParams {
  uint row_count;
  uint rows_per_invocation;
  uint pad0;
  uint pad1;
};

// frame_attributes: validity (border band, exclusion mask), surfel radius and confidence.
struct FrameAttributesParams {
  uint width;
  uint height;
  uint border_px;
  float focal_px;  // (fx + fy) / 2, for the radius
};

// A rigid transform as a unit quaternion (x, y, z, w) and a translation (xyz).
struct RigidParams {
  SS_VEC_ALIGN vec4 q;
  SS_VEC_ALIGN vec4 t;
};

// icp_terms: warp sampled surfels, associate them projectively, write residual + Jacobian rows.
// semantic_mode: 0 = rho 1 (SuPer), 1 = rho = exp(-jsd_scale JSD(s_i || s_o)) (Semantic-SuPer),
// 2 = only pairs whose labels (argmax) agree (NoSoftLabel).
struct IcpParams {
  CameraParams camera;
  RigidParams global;
  uint surfel_count;
  uint stride;  // surfel s = row * stride
  uint row_count;
  uint class_groups;  // vec4s of class scores per surfel and per pixel (1 or 2)
  float max_distance_m;
  float min_normal_cos;
  float sqrt_weight;  // sqrt(icp weight)
  float jsd_scale;    // kappa
  uint semantic_mode;
  uint pad0;
  uint pad1;
  uint pad2;
};

// morph_terms: 2-D residuals from a surfel's projection to the nearest boundary pixel of its
// class, for surfels projecting outside their class region (paper eq. 6).
struct MorphParams {
  CameraParams camera;
  RigidParams global;
  uint surfel_count;
  uint stride;
  uint row_count;  // samples; 2 rows each
  uint class_groups;
  float sqrt_weight;     // sqrt(morph weight)
  float dead_zone_px2;   // squared pixel distances below this give no residual
  float max_behind_m;    // a surfel farther than this behind the observed point at q is occluded
  float edge_offset_px;  // the target: this far from the boundary pixel's centre, towards q
  uint soft_labels;      // 1: weight by s_i(y) (1 - s_o(y))
  float max_offset_px;   // farther from its region than this, a surfel is mislabelled: no term
  uint listed;           // 1: invocation k evaluates sample candidates[k] (row_count of them)
  uint mark;             // 1 (listed 0): candidates[k] = 1 where sample k is not deep inside
  uint class_slots;      // where each class is in the nearest-boundary maps (BoundaryParams)
  uint pad0;
  uint pad1;
  uint pad2;
};

// flow_terms: optical-flow correspondence rows, 2 per sample (u then v).
struct FlowTermsParams {
  CameraParams camera;
  RigidParams global;
  uint surfel_count;
  uint stride;
  uint row_count;           // samples; 2 rows each
  float sqrt_weight;        // sqrt(flow weight)
  float huber_px;           // IRLS Huber threshold (pixels)
  float max_depth_gap_rel;  // visible in the previous frame: |z - z_prev| <= this * z
  uint pad1;
  uint pad2;
};

// point_splat: the model's surfel centres binned into the pixels of a (reduced) camera, the
// front layer's grey averaged: the flow term's reference image at DIS's matching resolution.
struct PointSplatParams {
  CameraParams camera;
  uint surfel_count;
  uint pass_index;        // 0: front depth, 1: front index and the front layer's sums, 2: resolve
  uint class_groups;      // of the surfel scores (0: no labels)
  float layer_depth_rel;  // in the front layer: depth <= front depth * (1 + this)
  float near_m;           // nearer surfels are not drawn
  uint pad0;
  uint pad1;
  uint pad2;
};

// class_boundaries: seeds for the jump flood. Pixel p of class c is a boundary pixel of c when a
// 4-neighbour has another class. One image holds 4 slots (the classes of class_slots there).
struct BoundaryParams {
  uint width;
  uint height;
  uint group;        // the image: slots 4 group .. 4 group + 3
  uint class_slots;  // nibble c: the slot of class c, 0xf: not held (ClassSlots)
};

// jump_flood: one pass with the given step over packed nearest-seed images (4 classes each).
struct JumpFloodParams {
  uint width;
  uint height;
  int step;
  uint pad0;
};

// warp_surfels: commit the deformation to all surfels (positions and normals in place).
struct WarpParams {
  RigidParams global;
  uint surfel_count;
  uint pad0;
  uint pad1;
  uint pad2;
};

// fusion_index_map: pass 0 = nearest depth per pixel, pass 1 = lowest index at that depth.
struct IndexMapParams {
  CameraParams camera;
  uint surfel_count;
  uint pass_index;
  uint pad0;
  uint pad1;
};

// fusion_compact: order-preserving compaction by a prefix sum, in three passes (pass_index 0:
// count per run of run_length elements, 1: exclusive scan of the counts, 2: scatter). Surfels:
// the kept ones (not stale and unstable); pixels: the new-surfel candidates.
struct CompactParams {
  uint count;  // surfels or pixels
  uint pass_index;
  uint run_count;  // runs of run_length elements (one invocation each in passes 0 and 2)
  uint run_length;
  uint frame;  // surfels: the current frame
  float unseen_frames_before_delete;
  float stable_confidence;
  uint class_groups;  // surfels: score vec4s per surfel (0: none)
  uint width;         // pixels: image width
  uint pad0;
  uint pad1;
  uint pad2;
};

// fusion_merge: merge measurements into the surfels that project to their pixel.
struct MergeParams {
  uint width;
  uint height;
  uint frame;
  uint class_groups;  // 0: no semantic scores
  float merge_distance_m;
  float merge_normal_cos;
  float confidence_cap;
  uint same_label_only;  // 1: a measurement only merges into a surfel of its label
  uint keep_colour;      // 1: a surfel keeps the colour it was born with
};

// splat_depth: surfels as oriented discs seen by a camera with pose (view_row0..2 = [R | t],
// camera = R x + t). Pass 0 = nearest depth per pixel, pass 1 = lowest index at that depth.
struct SplatParams {
  CameraParams camera;
  SS_VEC_ALIGN vec4 view_row0;
  SS_VEC_ALIGN vec4 view_row1;
  SS_VEC_ALIGN vec4 view_row2;
  uint surfel_count;
  uint pass_index;
  float max_splat_px;  // footprint half-width cap in pixels (larger discs are clipped)
  float near_m;        // nearer surfels are not drawn
};

// splat_shade: per pixel, the visible surfel's colour, semantic colour, normal, depth, label.
struct SplatShadeParams {
  CameraParams camera;
  SS_VEC_ALIGN vec4 view_row0;
  SS_VEC_ALIGN vec4 view_row1;
  SS_VEC_ALIGN vec4 view_row2;
  uint class_groups;  // 0: no scores (label 255, the palette's last entry)
  uint colour_only;   // 1: only colour and the label (attributes.x) are written
  uint pad1;
  uint pad2;
};

// Render loss (tracker/include/semsuper/tracker/render_loss.h): soft splatting, Gaussian window
// sums, SSIM terms and the gradient per surfel share these.
struct RenderLossParams {
  CameraParams camera;
  uint surfel_count;
  uint direction;  // gaussian_window: 0 along x, 1 along y
  float sigma_px;  // a surfel's contribution footprint
  float depth_window_m;
  int window_radius;  // SSIM window (2 r + 1)^2
  float window_sigma;
  float c1;
  float c2;
};

// render_rows: the render loss's gradient per sampled surfel as one solver row (render_loss.h).
struct RenderRowsParams {
  CameraParams camera;
  RigidParams global;
  uint surfel_count;
  uint stride;  // surfel s = row * stride
  uint row_count;
  float sqrt_alpha;  // sqrt(weight * stride / N)
  float sqrt_kappa;  // sqrt of the curvature per squared pixel
  uint pad0;
  uint pad1;
  uint pad2;
};

#ifdef __cplusplus
}  // namespace semsuper::gpu
#endif
#endif
