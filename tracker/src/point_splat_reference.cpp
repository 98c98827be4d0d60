// CPU reference of point_splat.comp: the same float arithmetic, the passes in order.
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "semsuper/tracker/point_splat.h"

namespace semsuper::tracker {

std::vector<glm::vec4> point_splat_reference(const CameraIntrinsics& cam,
                                             const PointSplatSettings& st,
                                             const SurfelArrays& surfels) {
  const std::size_t n = std::size_t{cam.width} * cam.height;
  std::vector<std::uint32_t> front(n, 0xffffffffu), index(n, 0xffffffffu), sum(n, 0), count(n, 0);
  // The pixel a surfel falls into (rounded projection of its centre), or -1.
  auto pixel_of = [&](std::size_t s) -> long {
    const glm::vec4& x = surfels.positions[s];
    if (!(x.z > st.near_m) || !(x.w > 0.0f)) return -1;
    const float u = std::nearbyint(cam.fx * x.x / x.z + cam.cx),
                v = std::nearbyint(cam.fy * x.y / x.z + cam.cy);
    if (u < 0 || v < 0 || u >= static_cast<float>(cam.width) || v >= static_cast<float>(cam.height))
      return -1;
    return static_cast<long>(v) * cam.width + static_cast<long>(u);
  };
  for (std::size_t s = 0; s < surfels.size(); ++s)
    if (const long i = pixel_of(s); i >= 0)
      front[i] = std::min(front[i], std::bit_cast<std::uint32_t>(surfels.positions[s].z));
  for (std::size_t s = 0; s < surfels.size(); ++s) {
    const long i = pixel_of(s);
    if (i < 0) continue;
    const float z = surfels.positions[s].z;
    if (std::bit_cast<std::uint32_t>(z) == front[i])
      index[i] = std::min(index[i], static_cast<std::uint32_t>(s));
    if (z <= std::bit_cast<float>(front[i]) * (1.0f + st.layer_depth_rel)) {
      const glm::vec4& c = surfels.colours[s];
      const float grey = std::clamp((c.r + c.g + c.b) * (1.0f / 3.0f), 0.0f, 1.0f);
      sum[i] += static_cast<std::uint32_t>(grey * 65535.0f + 0.5f);
      ++count[i];
    }
  }
  const std::uint32_t G = surfels.class_groups;
  std::vector<glm::vec4> out(n, glm::vec4(0.0f));
  for (std::size_t i = 0; i < n; ++i) {
    if (count[i] == 0) continue;
    const std::uint32_t s = index[i];
    std::uint32_t label = 255;
    float best = -1.0f;
    for (std::uint32_t g = 0; g < G; ++g)
      for (int c = 0; c < 4; ++c)
        if (surfels.scores[std::size_t{s} * G + g][c] > best) {
          best = surfels.scores[std::size_t{s} * G + g][c];
          label = 4 * g + static_cast<std::uint32_t>(c);
        }
    out[i] = glm::vec4(static_cast<float>(sum[i]) / (65535.0f * static_cast<float>(count[i])),
                       std::bit_cast<float>(front[i]), static_cast<float>(label), 1.0f);
  }
  return out;
}

}  // namespace semsuper::tracker
