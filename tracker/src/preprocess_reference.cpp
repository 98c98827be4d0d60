// CPU references of the preprocessing kernels: written for reading, not speed.
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <algorithm>
#include <array>
#include <cmath>

#include "semsuper/tracker/preprocess.h"

namespace semsuper::tracker {

std::vector<glm::vec4> depth_to_points_reference(const CameraIntrinsics& camera,
                                                 std::span<const float> depth_m,
                                                 const DepthRange& range) {
  std::vector<glm::vec4> points(std::size_t{camera.width} * camera.height, glm::vec4(0.0f));
  for (std::uint32_t v = 0; v < camera.height; ++v)
    for (std::uint32_t u = 0; u < camera.width; ++u) {
      const std::size_t i = std::size_t{v} * camera.width + u;
      const float z = depth_m[i];
      if (!(z > 0.0f && z >= range.min_depth_m && z <= range.max_depth_m)) continue;
      points[i] = glm::vec4((static_cast<float>(u) - camera.cx) * z / camera.fx,
                            (static_cast<float>(v) - camera.cy) * z / camera.fy, z, 1.0f);
    }
  return points;
}

std::vector<float> bilateral_depth_reference(std::span<const float> depth, std::uint32_t w,
                                             std::uint32_t h, const BilateralSettings& s) {
  auto valid = [](float z) { return z > 0.0f && z < 1e30f; };
  const float is = 1.0f / (2.0f * s.sigma_space_px * s.sigma_space_px);
  const float ir = 1.0f / (2.0f * s.sigma_range_m * s.sigma_range_m);
  std::vector<float> out(depth.size(), 0.0f);
  for (int y = 0; y < static_cast<int>(h); ++y)
    for (int x = 0; x < static_cast<int>(w); ++x) {
      const float z0 = depth[static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)];
      if (!valid(z0)) continue;
      float sum = 0.0f, weight = 0.0f;
      for (int dy = -s.radius_px; dy <= s.radius_px; ++dy)
        for (int dx = -s.radius_px; dx <= s.radius_px; ++dx) {
          const int qx = x + dx, qy = y + dy;
          if (qx < 0 || qy < 0 || qx >= static_cast<int>(w) || qy >= static_cast<int>(h)) continue;
          const float z = depth[static_cast<std::size_t>(qy) * w + static_cast<std::size_t>(qx)];
          if (!valid(z)) continue;
          const float wt =
              std::exp(-static_cast<float>(dx * dx + dy * dy) * is - (z - z0) * (z - z0) * ir);
          sum += wt * z;
          weight += wt;
        }
      out[static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)] = sum / weight;
    }
  return out;
}

std::vector<glm::vec4> estimate_normals_reference(std::span<const glm::vec4> points,
                                                  std::uint32_t width, std::uint32_t height,
                                                  float max_depth_jump_m, std::uint32_t radius_px) {
  // Counter-clockwise ring of the 8 neighbours, the same order as the shader.
  static constexpr std::array<std::array<int, 2>, 8> ring = {
      {{1, 0}, {1, -1}, {0, -1}, {-1, -1}, {-1, 0}, {-1, 1}, {0, 1}, {1, 1}}};
  std::vector<glm::vec4> normals(points.size(), glm::vec4(0.0f));
  const int r = static_cast<int>(std::max(radius_px, 1u));
  for (int v = r; v + r < static_cast<int>(height); ++v)
    for (int u = r; u + r < static_cast<int>(width); ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * width + static_cast<std::size_t>(u);
      const glm::vec4 c = points[i];
      if (!(c.w > 0.5f)) continue;
      std::array<glm::vec3, 8> d;
      bool all_valid = true;
      for (std::size_t k = 0; k < 8; ++k) {
        const glm::vec4 q =
            points[std::size_t(v + r * ring[k][1]) * width + std::size_t(u + r * ring[k][0])];
        all_valid = all_valid && q.w > 0.5f &&
                    (max_depth_jump_m <= 0.0f || std::abs(q.z - c.z) <= max_depth_jump_m);
        d[k] = glm::vec3(q) - glm::vec3(c);
      }
      if (!all_valid) continue;
      glm::vec3 sum(0.0f);
      for (std::size_t k = 0; k < 8; ++k) sum += glm::cross(d[k], d[(k + 1) % 8]);
      const float len = glm::length(sum);
      if (!(len > 1e-20f)) continue;
      glm::vec3 n = sum / len;
      if (glm::dot(n, glm::vec3(c)) > 0.0f) n = -n;
      normals[i] = glm::vec4(n, 1.0f);
    }
  return normals;
}

}  // namespace semsuper::tracker
