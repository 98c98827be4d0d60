// fusion_compact: fusion's deletions and additions on the device, by order-preserving prefix-sum
// compaction (so the model is never downloaded and uploaded whole): the surfels kept, in order,
// with the indices of the deleted ones; and the new-surfel candidate pixels, in pixel order,
// with the count of merged pixels.
#pragma once
#include <glm/vec4.hpp>

#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

/// The deletion rule: a surfel unseen for more than unseen_frames_before_delete frames (frame -
/// colour.w) whose confidence (normal.w) is still below stable_confidence is deleted.
struct CompactSettings {
  std::uint32_t frame = 0;
  float unseen_frames_before_delete = 30.0f;
  float stable_confidence = 10.0f;
};

bool surfel_kept(const CompactSettings& s, const glm::vec4& normal, const glm::vec4& colour);

struct CompactedSurfels {
  SurfelArrays kept;                   ///< in their old order
  std::vector<std::uint32_t> deleted;  ///< old indices, ascending
};
CompactedSurfels fusion_compact_surfels_reference(const SurfelArrays& surfels,
                                                  const CompactSettings& settings);

/// A pixel fusion_merge flagged as a new-surfel candidate, with the frame's maps there.
struct FusionCandidate {
  glm::vec4 point, normal, attributes;  ///< attributes: radius, confidence
  std::uint32_t pixel = 0;
};
struct CompactedPixels {
  std::vector<FusionCandidate> candidates;  ///< in pixel order
  std::uint32_t merged = 0;                 ///< pixels flagged kMerged
};
CompactedPixels fusion_compact_pixels_reference(std::span<const std::uint32_t> flags,
                                                std::span<const glm::vec4> points,
                                                std::span<const glm::vec4> normals,
                                                std::span<const glm::vec4> attributes);

class FusionCompactKernel {
 public:
  explicit FusionCompactKernel(engine::Context& context);
  /// Runs over n elements (sizes the offsets buffers below).
  static std::uint32_t run_count(std::uint32_t n);

  /// Passes 0-1 over `surfels`: afterwards surfel_offsets[run_count(surfels.count)] holds the
  /// number kept. surfel_offsets: run_count + 1 uints.
  void record_surfel_count(engine::Recorder& rec, const SurfelBuffers& surfels,
                           const CompactSettings& settings,
                           const engine::Buffer& surfel_offsets) const;
  /// Pass 2 (after record_surfel_count in the same or an earlier submission): the kept surfels
  /// into `out` (room for the kept ones, same class_groups), the deleted indices into `deleted`.
  void record_surfel_scatter(engine::Recorder& rec, const SurfelBuffers& surfels,
                             const SurfelBuffers& out, const CompactSettings& settings,
                             const engine::Buffer& surfel_offsets,
                             const engine::Buffer& deleted) const;
  /// All three passes over fusion_merge's flags: candidates (4 vec4s each, room for every pixel)
  /// and pixel_offsets (2 (run_count + 1) uints; read_pixels decodes both).
  void record_pixels(engine::Recorder& rec, std::uint32_t width, std::uint32_t height,
                     const engine::Buffer& flags, const FrameMaps& maps,
                     const engine::Buffer& pixel_offsets, const engine::Buffer& candidates) const;
  /// After record_pixels was submitted: the candidates and merged count, reading only what the
  /// candidates occupy.
  static CompactedPixels read_pixels(std::uint32_t pixels,
                                     const engine::TypedBuffer<std::uint32_t>& pixel_offsets,
                                     const engine::TypedBuffer<glm::vec4>& candidates);

 private:
  engine::Kernel surfels_, pixels_;
};

}  // namespace semsuper::tracker
