// morph_terms: the semantic morphing loss' residual and Jacobian rows (paper eq. 6).
#pragma once
#include <glm/vec4.hpp>

#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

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
  /// Where each class's map is in `nearest` (ClassSlots::packed; default: class c in slot c).
  std::uint32_t class_slots = 0x76543210u;
};

/// Rows of the morphing loss, 2 per sample with a term (u then v), icp_terms' layout, compact
/// and in sample order, float [2] = the sample index (uint bits). `nearest`: one map per class
/// slot group (as NearestBoundaryKernel::result, slots by settings.class_slots); labels /
/// excluded per pixel.
TermRows morph_terms_reference(const CameraIntrinsics& camera, const Rigid& global,
                               std::span<const GpuNode> nodes, const SurfelArrays& surfels,
                               std::span<const std::uint32_t> labels,
                               std::span<const std::uint32_t> excluded,
                               std::span<const glm::vec4> observed_points,
                               std::span<const glm::vec4> frame_scores,
                               std::span<const std::vector<glm::uvec4>> nearest,
                               std::uint32_t stride, const MorphSettings& settings);

/// The samples not deep inside their class region before the warp (ascending): those whose
/// unwarped projection lies outside the image, on another class, or within the nearest-boundary
/// maps' reach of their class's boundary. Only they can give rows, whatever the deformation.
std::vector<std::uint32_t> morph_candidates_reference(
    const CameraIntrinsics& camera, const SurfelArrays& surfels,
    std::span<const std::uint32_t> labels, std::span<const std::vector<glm::uvec4>> nearest,
    std::uint32_t stride, std::uint32_t class_slots = 0x76543210u);

/// Which samples a morph_terms dispatch visits: every one (mark, if set, receives one uint per
/// sample: 1 for the candidates of morph_candidates_reference, 0 for the others), or the
/// `listed` ones whose indices (ascending) `list` holds.
struct MorphSamples {
  const engine::Buffer* mark = nullptr;
  const engine::Buffer* list = nullptr;
  std::uint32_t listed = 0;
};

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
  /// Reads the surfels' positions, skinning and scores, the frame's points, labels, exclusion
  /// and scores, and the nearest-boundary maps (slots by settings.class_slots; nearest1 may be
  /// nearest0 with at most 4 classes held). rows: >= 2 * samples * kIcpRowFloats floats, written
  /// compactly (see morph_terms.comp); row_pairs: one uint, zeroed here, then the number of row
  /// pairs written; partials: >= 2 * group_count floats (of the samples visited: `samples.listed`
  /// with a list). The rows are the same whether a sample was visited through the list or not.
  void record(engine::Recorder& rec, const CameraIntrinsics& camera, const SurfelBuffers& surfels,
              const NodeTables& nodes, const FrameMaps& frame, const engine::Image& nearest0,
              const engine::Image& nearest1, std::uint32_t stride, const MorphSettings& settings,
              const engine::Buffer& rows, const engine::Buffer& partials,
              const engine::Buffer& row_pairs, const MorphSamples& samples = {}) const;
  /// The written rows, sorted by sample index (host side of the compact layout).
  static std::vector<float> sorted_rows(std::vector<float> rows, std::uint32_t row_pairs);

 private:
  engine::Kernel kernel_, many_;  ///< node tables in uniform / storage buffers
};

}  // namespace semsuper::tracker
