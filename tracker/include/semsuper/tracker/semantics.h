// The semantic parts of Semantic-SuPer (REFERENCE.md sections 2-4, paper section III-C), each
// kernel with its CPU reference:
//   class scores      up to 8 classes per surfel / pixel as 2 groups of 4 (glm::vec4)
//   JSD               Jensen-Shannon divergence, natural log, in [0, ln 2]
//   class_boundaries  jump-flood seeds: boundary pixels of every class region
//   jump_flood        1+JFA passes: per pixel, the nearest boundary pixel of each class
//   morph_terms       the morphing loss' residual / Jacobian rows (eq. 6)
#pragma once
#include <glm/vec2.hpp>
#include <glm/vec4.hpp>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/ed_graph.h"
#include "semsuper/tracker/surfel_kernels.h"

namespace semsuper::tracker {

inline constexpr std::uint32_t kMaxClassGroups = 2;
inline constexpr std::uint32_t kMaxClasses = 4 * kMaxClassGroups;
/// "No boundary pixel of this class" in the nearest-boundary maps.
inline constexpr std::uint32_t kNoSeed = 0xffffffffu;

/// vec4 groups needed for `classes` class scores (0 for 0).
constexpr std::uint32_t class_groups_for(std::uint32_t classes) {
  return (classes + 3) / 4;
}

using ClassScores = std::array<glm::vec4, kMaxClassGroups>;

/// JSD(a || b) over `groups` vec4s, natural log, 0 log 0 = 0 (mirrors semantics.glsl).
float jsd(const ClassScores& a, const ClassScores& b, std::uint32_t groups);
/// The same on plain vectors of equal length, in double: the readable definition.
double jsd(std::span<const double> a, std::span<const double> b);
/// Soft semantic graph: edge weights exp(-kappa JSD(s_j || s_k)) of the nodes' scores, triangle
/// weights the smallest of their three node pairs' (a soft version of NoSoftLabel's
/// class-restricted edges). Needs graph.scores; kappa 0 clears the weights (all 1).
void weigh_graph_by_semantics(EdGraph& graph, double kappa);
/// The first class with the highest score.
std::uint32_t argmax_class(const ClassScores& s, std::uint32_t groups);

/// Packs pixel (x, y) as x | y << 16 (images up to 65535 x 65534).
constexpr std::uint32_t pack_pixel(std::uint32_t x, std::uint32_t y) {
  return x | (y << 16);
}
inline glm::ivec2 unpack_pixel(std::uint32_t s) {
  return {static_cast<int>(s & 0xffffu), static_cast<int>(s >> 16)};
}

// --- nearest boundary pixels (class_boundaries + jump_flood) ----------------------------------

/// Seeds for classes first_class .. first_class + 3 (one channel each): a pixel of class c with
/// a 4-neighbour inside the image of another class holds its own packed position, else kNoSeed.
std::vector<glm::uvec4> class_boundaries_reference(std::span<const std::uint32_t> labels,
                                                   std::uint32_t width, std::uint32_t height,
                                                   std::uint32_t first_class,
                                                   std::uint32_t class_count);
/// One jump-flood pass (mirrors jump_flood.comp exactly, ties included).
std::vector<glm::uvec4> jump_flood_pass_reference(std::span<const glm::uvec4> seeds,
                                                  std::uint32_t width, std::uint32_t height,
                                                  int step);
/// The 1+JFA step sequence: 1, then N/2, N/4, ..., 1 with N the power of two >= max(W, H).
/// With max_distance_px > 0, N is only the power of two > max_distance_px: boundary pixels up
/// to that far (Chebyshev) are found, farther ones may not be (fewer passes).
std::vector<int> jump_flood_steps(std::uint32_t width, std::uint32_t height,
                                  std::uint32_t max_distance_px = 0);
/// Seeds, then every pass: what NearestBoundaryKernel computes, bit for bit.
std::vector<glm::uvec4> nearest_boundary_reference(std::span<const std::uint32_t> labels,
                                                   std::uint32_t width, std::uint32_t height,
                                                   std::uint32_t first_class,
                                                   std::uint32_t class_count,
                                                   std::uint32_t max_distance_px = 0);
/// The exact answer by brute force (nearest boundary pixel, lowest packed value on ties), for
/// measuring how far the jump flood is from it.
std::vector<glm::uvec4> nearest_boundary_exact(std::span<const std::uint32_t> labels,
                                               std::uint32_t width, std::uint32_t height,
                                               std::uint32_t first_class,
                                               std::uint32_t class_count);

/// Once per frame: the nearest boundary pixel of every class at every pixel, as packed
/// positions in rgba32ui images (image g holds classes 4g .. 4g + 3). All four classes of an
/// image flood together, so 4 classes cost one set of passes (storage images: LAVAPIPE.md).
class NearestBoundaryKernel {
 public:
  /// max_distance_px > 0: only boundary pixels up to that far are needed (fewer passes; see
  /// jump_flood_steps). The morph term needs its reach, 5 px by default.
  NearestBoundaryKernel(engine::Context& context, std::uint32_t width, std::uint32_t height,
                        std::uint32_t max_distance_px = 0);
  /// labels: width * height uints. Records seeds and all passes with their barriers.
  void record(engine::Recorder& rec, const engine::Buffer& labels, std::uint32_t class_count);
  /// The result for classes 4g .. 4g + 3 (valid after the recorded work ran).
  const engine::Image& result(std::uint32_t group) const;
  std::uint32_t passes() const { return static_cast<std::uint32_t>(steps_.size()); }

 private:
  engine::Kernel seeds_kernel_, flood_kernel_;
  std::uint32_t width_, height_;
  std::vector<int> steps_;
  std::array<std::array<engine::Image, 2>, kMaxClassGroups> images_;  // ping-pong per group
};

// --- morph_terms ------------------------------------------------------------------------------

struct MorphSettings {
  float sqrt_weight = 1.0f;
  float dead_zone_px2 = 0.0f;  ///< squared pixel offsets below this give no residual
  /// Farther than this behind the observed point at its pixel, a surfel is occluded (no term).
  float max_behind_m = 0.001f;
  /// The region's edge lies half a pixel beyond its boundary pixel's centre: the residual aims
  /// there (0 = at the centre, as the paper), so a surfel exactly on the edge is not pulled.
  float edge_offset_px = 0.5f;
  /// Weight by s_i(y) (1 - s_o(y)): how likely the surfel is of class y and the pixel not.
  bool soft_labels = false;
  /// Farther than this from its class region, a surfel is taken as mislabelled: no term.
  float max_offset_px = 1e9f;
};

/// Rows of the morphing loss, 2 per sample with a term (u then v), icp_terms' layout, compact
/// and in sample order, float [2] = the sample index (uint bits). `nearest`: one map per class
/// group (as NearestBoundaryKernel::result); labels / excluded per pixel.
IcpResult morph_terms_reference(const CameraIntrinsics& camera, const Rigid& global,
                                std::span<const GpuNode> nodes, const SurfelArrays& surfels,
                                std::span<const std::uint32_t> labels,
                                std::span<const std::uint32_t> excluded,
                                std::span<const glm::vec4> observed_points,
                                std::span<const glm::vec4> frame_scores,
                                std::span<const std::vector<glm::uvec4>> nearest,
                                std::uint32_t stride, const MorphSettings& settings);

class MorphTermsKernel {
 public:
  static constexpr std::uint32_t kLocalSize = 256;
  explicit MorphTermsKernel(engine::Context& context);
  static std::uint32_t sample_count(std::uint32_t surfel_count, std::uint32_t stride) {
    return (surfel_count + stride - 1) / stride;
  }
  std::uint32_t group_count(std::uint32_t samples) const {
    return (samples + kLocalSize - 1) / kLocalSize;
  }
  /// rows: >= 2 * samples * kIcpRowFloats floats, written compactly (see morph_terms.comp);
  /// row_pairs: one uint, zeroed here, then the number of row pairs written; partials: >= 2 *
  /// group_count floats. nearest1 may be nearest0 when there are at most 4 classes.
  void record(engine::Recorder& rec, const CameraIntrinsics& camera, const Rigid& global,
              std::uint32_t surfel_count, std::uint32_t stride, std::uint32_t class_groups,
              const MorphSettings& settings, const engine::Buffer& positions,
              const engine::Buffer& node_ids, const engine::Buffer& weights,
              const engine::Buffer& nodes, const engine::Buffer& affines,
              const engine::Buffer& surfel_scores, const engine::Buffer& labels,
              const engine::Buffer& excluded, const engine::Buffer& frame_scores,
              const engine::Image& observed_points, const engine::Image& nearest0,
              const engine::Image& nearest1, const engine::Buffer& rows,
              const engine::Buffer& partials, const engine::Buffer& row_pairs) const;
  /// The written rows, sorted by sample index (host side of the compact layout).
  static std::vector<float> sorted_rows(std::vector<float> rows, std::uint32_t row_pairs);

 private:
  engine::Kernel kernel_, many_;  ///< node tables in uniform / storage buffers
};

}  // namespace semsuper::tracker
