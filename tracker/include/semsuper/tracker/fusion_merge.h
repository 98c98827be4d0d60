// fusion_merge: merge measurements into the surfels the index map found; flag new-surfel
// candidates.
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

struct MergeSettings {
  float merge_distance_m = 0.003f;
  float merge_normal_cos = 0.8f;
  float confidence_cap = 2400.0f;
  /// With scores: a measurement merges only into a surfel of its own label (argmax), so fusion
  /// never pulls a surfel of one class onto another class's surface (docs/method.md).
  bool same_label_only = false;
  /// A surfel keeps the colour it was born with: the texture the flow term's model rendering
  /// shows then moves with the surfels, so drift shows as flow (docs/flow.md).
  bool keep_colour = false;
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
  /// Reads the frame's points, normals, attributes and colours (and scores when
  /// frame.class_groups > 0, which then need the surfels' too); updates the surfels' positions,
  /// normals, colours (and scores); writes a MergeFlag per pixel. frame_index: the frame number
  /// stored as "last seen".
  void record(engine::Recorder& rec, std::uint32_t width, std::uint32_t height,
              std::uint32_t frame_index, const MergeSettings& settings, const FrameMaps& frame,
              const SurfelBuffers& surfels, const engine::Buffer& index_map,
              const engine::Buffer& flags) const;

 private:
  engine::Kernel kernel_;
};

}  // namespace semsuper::tracker
