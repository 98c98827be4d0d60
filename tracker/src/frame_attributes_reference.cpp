// CPU reference of frame_attributes.comp: the readable spec.
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "semsuper/tracker/frame_attributes.h"

namespace semsuper::tracker {

FrameAttributesReference frame_attributes_reference(std::span<const glm::vec4> points,
                                                    std::span<const glm::vec4> normals,
                                                    std::span<const std::uint32_t> excluded,
                                                    std::uint32_t width, std::uint32_t height,
                                                    std::uint32_t border_px, float focal_px) {
  FrameAttributesReference r{{points.begin(), points.end()},
                             {normals.begin(), normals.end()},
                             std::vector<glm::vec4>(points.size(), glm::vec4(0.0f))};
  const auto b = static_cast<std::int64_t>(border_px);
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; ++x) {
      const std::size_t i = std::size_t{y} * width + x;
      const bool inside = x >= b && y >= b && x + b < width && y + b < height;
      const bool valid = points[i].w > 0.5f && normals[i].w > 0.5f && inside && excluded[i] == 0;
      if (!valid) {
        r.points[i] = glm::vec4(0.0f);
        r.normals[i] = glm::vec4(0.0f);
        continue;
      }
      r.attributes[i].x = points[i].z / (std::sqrt(2.0f) * focal_px *
                                         std::clamp(std::abs(normals[i].z), 0.26f, 1.0f));
      const float xn =
          2.0f * static_cast<float>(x) / static_cast<float>(std::max(width, 2u) - 1) - 1.0f;
      const float yn =
          2.0f * static_cast<float>(y) / static_cast<float>(std::max(height, 2u) - 1) - 1.0f;
      r.attributes[i].y = std::exp(-(xn * xn + yn * yn) / (2.0f * 0.6f * 0.6f));
    }
  return r;
}

}  // namespace semsuper::tracker
