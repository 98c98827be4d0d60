// The tracker's per-frame kernels after preprocessing, each with its CPU reference (same
// parameters, same float operations where it matters), which doubles as the readable spec:
//   frame_attributes  validity, surfel radius and confidence of a frame
//   icp_terms         warp + projective association + point-to-plane residual / Jacobian rows
//   warp_surfels      commit of the deformation to the surfels
//   fusion_index_map  which surfel each pixel sees (deterministic, two passes)
//   fusion_merge      merge measurements into seen surfels; flag new-surfel candidates
#pragma once
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/params.h"

namespace semsuper::tracker {

/// An ED node as the kernels read it (matches EdNode in shaders/include/warp.glsl).
struct GpuNode {
  glm::vec4 g{0.0f};                    ///< rest position xyz
  glm::vec4 q{0.0f, 0.0f, 0.0f, 1.0f};  ///< rotation (x, y, z, w)
  glm::vec4 b{0.0f};                    ///< translation xyz
};

/// A node's motion as the rows of [R | g + b - R g], R the rotation of q / |q| (matches EdAffine
/// in warp.glsl). The kernels warp with these; the Jacobians use GpuNode's q and g.
struct GpuNodeAffine {
  glm::vec4 rows[3];
};
GpuNodeAffine node_affine(const GpuNode& node);
std::vector<GpuNodeAffine> node_affines(std::span<const GpuNode> nodes);

/// A rigid transform: unit quaternion (x, y, z, w) and translation.
struct Rigid {
  glm::vec4 q{0.0f, 0.0f, 0.0f, 1.0f};
  glm::vec3 t{0.0f};
};

/// Surfels, structure of arrays, as on the device.
struct SurfelArrays {
  std::vector<glm::vec4> positions;  ///< xyz (m, current camera frame), radius (m)
  std::vector<glm::vec4> normals;    ///< xyz (unit), confidence
  std::vector<glm::vec4> colours;    ///< rgb (linear 0-1), frame last seen
  std::vector<glm::uvec4> node_ids;  ///< 4 ED nodes
  std::vector<glm::vec4> weights;    ///< skinning weights, sum 1
  /// Semantic scores: class_groups vec4s per surfel (classes 4g .. 4g + 3), summing to 1; empty
  /// when the frames carry no semantics (class_groups 0).
  std::uint32_t class_groups = 0;
  std::vector<glm::vec4> scores;
  std::size_t size() const { return positions.size(); }
  void resize(std::size_t n);
};

/// Warp of one surfel (eqs. 1-2): p~ = T_g sum_k w_k [R_k (p - g_k) + g_k + b_k],
/// n~ = R_g normalise(sum_k w_k R_k n). Shared by the references.
void warp_surfel(const Rigid& global, std::span<const GpuNode> nodes, const glm::vec4& position,
                 const glm::vec4& normal, const glm::uvec4& ids, const glm::vec4& weights,
                 glm::vec3& out_position, glm::vec3& out_normal, glm::vec3* pre_global = nullptr);

/// One solver row (icp_terms' 48-float layout) for a residual whose derivative with respect to
/// the warped point is `a`; y is the node blend before T_g (see warp_surfel). Shared by the
/// ICP and morph references; mirrors shaders/include/jacobian_rows.glsl.
void write_jacobian_row(float* row, float residual, const glm::vec3& a, const Rigid& global,
                        std::span<const GpuNode> nodes, const glm::vec4& position,
                        const glm::vec3& y, const glm::uvec4& ids, const glm::vec4& weights);

// --- frame_attributes -------------------------------------------------------------------------

struct FrameAttributesReference {
  std::vector<glm::vec4> points, normals;  ///< with w = 0 where invalid
  std::vector<glm::vec4> attributes;       ///< radius, confidence, 0, 0
};
FrameAttributesReference frame_attributes_reference(std::span<const glm::vec4> points,
                                                    std::span<const glm::vec4> normals,
                                                    std::span<const std::uint32_t> excluded,
                                                    std::uint32_t width, std::uint32_t height,
                                                    std::uint32_t border_px, float focal_px);

class FrameAttributesKernel {
 public:
  explicit FrameAttributesKernel(engine::Context& context);
  void record(engine::Recorder& rec, const engine::Image& points, const engine::Image& normals,
              const engine::Buffer& excluded, const engine::Image& attributes,
              std::uint32_t border_px, float focal_px) const;

 private:
  engine::Kernel kernel_;
};

// --- icp_terms --------------------------------------------------------------------------------

struct IcpSettings {
  float max_distance_m = 0.01f;
  float min_normal_cos = 0.7071f;
  float sqrt_weight = 1.0f;
  SemanticIcp semantic = SemanticIcp::none;
  float jsd_scale = 1.0f;  ///< kappa
};

/// Floats per ICP row and their layout (see shaders/icp_terms.comp).
inline constexpr std::uint32_t kIcpRowFloats = 48;
struct IcpResult {
  std::vector<float> rows;  ///< row_count * kIcpRowFloats
  double cost = 0;          ///< sum of r^2
  std::uint32_t count = 0;  ///< valid correspondences
};

IcpResult icp_terms_reference(const CameraIntrinsics& camera, const Rigid& global,
                              std::span<const GpuNode> nodes, const SurfelArrays& surfels,
                              std::span<const glm::vec4> observed_points,
                              std::span<const glm::vec4> observed_normals, std::uint32_t stride,
                              const IcpSettings& settings,
                              std::span<const glm::vec4> observed_scores = {});

/// Semantic scores on the device: class_groups vec4s per surfel and per pixel. Kernels that
/// do not use them (SemanticIcp::none, class_groups 0) bind stand-ins and read nothing.
struct ScoreBuffers {
  std::uint32_t class_groups = 0;
  const engine::Buffer* surfel_scores = nullptr;
  const engine::Buffer* frame_scores = nullptr;
};

class IcpTermsKernel {
 public:
  static constexpr std::uint32_t kLocalSize = 256;
  explicit IcpTermsKernel(engine::Context& context);
  std::uint32_t group_count(std::uint32_t rows) const {
    return (rows + kLocalSize - 1) / kLocalSize;
  }
  /// rows: >= row_count * kIcpRowFloats floats; partials: >= 2 * group_count floats.
  void record(engine::Recorder& rec, const CameraIntrinsics& camera, const Rigid& global,
              std::uint32_t surfel_count, std::uint32_t stride, const IcpSettings& settings,
              const engine::Buffer& positions, const engine::Buffer& normals,
              const engine::Buffer& node_ids, const engine::Buffer& weights,
              const engine::Buffer& nodes, const engine::Buffer& affines,
              const engine::Image& observed_points, const engine::Image& observed_normals,
              const engine::Buffer& rows, const engine::Buffer& partials,
              const ScoreBuffers& scores = {}) const;
  static std::uint32_t row_count(std::uint32_t surfel_count, std::uint32_t stride) {
    return (surfel_count + stride - 1) / stride;
  }

 private:
  engine::Kernel kernel_, many_;  ///< node tables in uniform / storage buffers
};

// --- warp_surfels -----------------------------------------------------------------------------

void warp_surfels_reference(const Rigid& global, std::span<const GpuNode> nodes,
                            SurfelArrays& surfels);

class WarpSurfelsKernel {
 public:
  explicit WarpSurfelsKernel(engine::Context& context);
  void record(engine::Recorder& rec, const Rigid& global, std::uint32_t surfel_count,
              const engine::Buffer& positions, const engine::Buffer& normals,
              const engine::Buffer& node_ids, const engine::Buffer& weights,
              const engine::Buffer& affines) const;

 private:
  engine::Kernel kernel_, many_;  ///< node tables in uniform / storage buffers
};

// --- fusion -----------------------------------------------------------------------------------

inline constexpr std::uint32_t kNoSurfel = 0xffffffffu;

/// Per pixel, the nearest surfel projecting there (lowest index on equal depth), or kNoSurfel.
std::vector<std::uint32_t> fusion_index_map_reference(const CameraIntrinsics& camera,
                                                      std::span<const glm::vec4> positions);

class FusionIndexMapKernel {
 public:
  explicit FusionIndexMapKernel(engine::Context& context);
  /// Clears both maps and runs both passes (with the barriers between them).
  void record(engine::Recorder& rec, const CameraIntrinsics& camera, std::uint32_t surfel_count,
              const engine::Buffer& positions, const engine::Buffer& depth_map,
              const engine::Buffer& index_map) const;

 private:
  engine::Kernel kernel_;
};

struct MergeSettings {
  float merge_distance_m = 0.003f;
  float merge_normal_cos = 0.8f;
  float confidence_cap = 2400.0f;
  /// With scores: a measurement merges only into a surfel of its own label (argmax), so fusion
  /// never pulls a surfel of one class onto another class's surface (README "Semantic terms").
  bool same_label_only = false;
};

enum MergeFlag : std::uint32_t { kInvalidPixel = 0, kMerged = 1, kNewCandidate = 2, kNeither = 3 };

/// Updates `surfels` in place (scores too when surfels.class_groups > 0, from
/// `frame_scores`: class_groups vec4s per pixel); returns the per-pixel flags.
std::vector<std::uint32_t> fusion_merge_reference(
    std::uint32_t width, std::uint32_t height, std::uint32_t frame, const MergeSettings& settings,
    std::span<const glm::vec4> points, std::span<const glm::vec4> normals,
    std::span<const glm::vec4> attributes, std::span<const glm::vec4> colours,
    std::span<const std::uint32_t> index_map, SurfelArrays& surfels,
    std::span<const glm::vec4> frame_scores = {});

class FusionMergeKernel {
 public:
  explicit FusionMergeKernel(engine::Context& context);
  void record(engine::Recorder& rec, std::uint32_t width, std::uint32_t height, std::uint32_t frame,
              const MergeSettings& settings, const engine::Image& points,
              const engine::Image& normals, const engine::Image& attributes,
              const engine::Buffer& colours, const engine::Buffer& index_map,
              const engine::Buffer& positions, const engine::Buffer& surfel_normals,
              const engine::Buffer& surfel_colours, const engine::Buffer& flags,
              const ScoreBuffers& scores = {}) const;

 private:
  engine::Kernel kernel_;
};

}  // namespace semsuper::tracker
