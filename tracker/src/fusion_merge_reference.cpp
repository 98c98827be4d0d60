// CPU reference of fusion_merge.comp.
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "semsuper/tracker/fusion_merge.h"
#include "semsuper/tracker/semantics.h"

namespace semsuper::tracker {

std::vector<std::uint32_t> fusion_merge_reference(
    std::uint32_t width, std::uint32_t height, std::uint32_t frame, const MergeSettings& st,
    std::span<const glm::vec4> points, std::span<const glm::vec4> normals,
    std::span<const glm::vec4> attributes, std::span<const glm::vec4> colours,
    std::span<const std::uint32_t> index_map, SurfelArrays& sf,
    std::span<const glm::vec4> frame_scores) {
  const std::uint32_t G = sf.class_groups;
  if (G > 0 && frame_scores.size() != points.size() * G)
    throw std::invalid_argument("fusion_merge_reference: frame scores do not match the surfels'");
  std::vector<std::uint32_t> flags(std::size_t{width} * height, kInvalidPixel);
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; ++x) {
      const std::size_t i = std::size_t{y} * width + x;
      if (points[i].w < 0.5f) continue;
      const std::uint32_t s = index_map[i];
      if (s != kNoSurfel) {
        const glm::vec4 pos = sf.positions[s], nrm = sf.normals[s];
        const glm::vec3 n_new(normals[i]);
        bool same_label = true;
        if (st.same_label_only && G > 0) {
          ClassScores a{}, b{};
          for (std::uint32_t g = 0; g < G; ++g) {
            a[g] = sf.scores[std::size_t{s} * G + g];
            b[g] = frame_scores[i * G + g];
          }
          same_label = argmax_class(a, G) == argmax_class(b, G);
        }
        if (same_label &&
            glm::length(glm::vec3(pos) - glm::vec3(points[i])) <= st.merge_distance_m &&
            glm::dot(glm::vec3(nrm), n_new) >= st.merge_normal_cos) {
          const float c = nrm.w, c_new = attributes[i].y, total = c + c_new;
          sf.positions[s] = glm::vec4((c * glm::vec3(pos) + c_new * glm::vec3(points[i])) / total,
                                      (c * pos.w + c_new * attributes[i].x) / total);
          sf.normals[s] = glm::vec4(glm::normalize(c * glm::vec3(nrm) + c_new * n_new),
                                    std::min(total, st.confidence_cap));
          const glm::vec3 rgb =
              st.keep_colour
                  ? glm::vec3(sf.colours[s])
                  : (c * glm::vec3(sf.colours[s]) + c_new * glm::vec3(colours[i])) / total;
          sf.colours[s] = glm::vec4(rgb, static_cast<float>(frame));
          ClassScores fused{};
          float sum = 0.0f;
          for (std::uint32_t g = 0; g < G; ++g) {
            fused[g] =
                (c * sf.scores[std::size_t{s} * G + g] + c_new * frame_scores[i * G + g]) / total;
            sum += fused[g].x + fused[g].y + fused[g].z + fused[g].w;
          }
          for (std::uint32_t g = 0; g < G; ++g)
            sf.scores[std::size_t{s} * G + g] = fused[g] / std::max(sum, 1e-20f);
          flags[i] = kMerged;
          continue;
        }
      }
      bool empty = true;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto qx = static_cast<std::uint32_t>(
              std::clamp(static_cast<int>(x) + dx, 0, static_cast<int>(width) - 1));
          const auto qy = static_cast<std::uint32_t>(
              std::clamp(static_cast<int>(y) + dy, 0, static_cast<int>(height) - 1));
          empty = empty && index_map[std::size_t{qy} * width + qx] == kNoSurfel;
        }
      flags[i] = empty ? kNewCandidate : kNeither;
    }
  return flags;
}

}  // namespace semsuper::tracker
