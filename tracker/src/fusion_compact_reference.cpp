// CPU references of fusion_compact_surfels.comp and fusion_compact_pixels.comp: the sequential
// loops the prefix sums reproduce.
#include "semsuper/tracker/fusion_compact.h"
#include "semsuper/tracker/fusion_merge.h"

namespace semsuper::tracker {

bool surfel_kept(const CompactSettings& s, const glm::vec4& normal, const glm::vec4& colour) {
  const bool stale = static_cast<float>(s.frame) - colour.w > s.unseen_frames_before_delete;
  return !(stale && normal.w < s.stable_confidence);
}

CompactedSurfels fusion_compact_surfels_reference(const SurfelArrays& in,
                                                  const CompactSettings& settings) {
  CompactedSurfels out;
  const std::uint32_t groups = in.class_groups;
  out.kept.class_groups = groups;
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (!surfel_kept(settings, in.normals[i], in.colours[i])) {
      out.deleted.push_back(static_cast<std::uint32_t>(i));
      continue;
    }
    out.kept.positions.push_back(in.positions[i]);
    out.kept.normals.push_back(in.normals[i]);
    out.kept.colours.push_back(in.colours[i]);
    out.kept.node_ids.push_back(in.node_ids[i]);
    out.kept.weights.push_back(in.weights[i]);
    for (std::uint32_t g = 0; g < groups; ++g) out.kept.scores.push_back(in.scores[i * groups + g]);
  }
  return out;
}

CompactedPixels fusion_compact_pixels_reference(std::span<const std::uint32_t> flags,
                                                std::span<const glm::vec4> points,
                                                std::span<const glm::vec4> normals,
                                                std::span<const glm::vec4> attributes) {
  CompactedPixels out;
  for (std::size_t i = 0; i < flags.size(); ++i) {
    out.merged += flags[i] == kMerged;
    if (flags[i] == kNewCandidate)
      out.candidates.push_back(
          {points[i], normals[i], attributes[i], static_cast<std::uint32_t>(i)});
  }
  return out;
}

}  // namespace semsuper::tracker
