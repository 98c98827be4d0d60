// CPU reference of fusion_index_map.comp.
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "semsuper/tracker/fusion_index_map.h"

namespace semsuper::tracker {

std::vector<std::uint32_t> fusion_index_map_reference(const CameraIntrinsics& cam,
                                                      std::span<const glm::vec4> positions) {
  const std::size_t n = std::size_t{cam.width} * cam.height;
  std::vector<float> depth(n, INFINITY);
  std::vector<std::uint32_t> index(n, kNoSurfel);
  for (std::uint32_t s = 0; s < positions.size(); ++s) {
    const glm::vec3 x(positions[s]);
    if (x.z <= 1e-4f) continue;
    // round() of the shader rounds half away from zero, like std::round.
    const long u = std::lround(cam.fx * x.x / x.z + cam.cx),
               v = std::lround(cam.fy * x.y / x.z + cam.cy);
    if (u < 0 || v < 0 || u >= static_cast<long>(cam.width) || v >= static_cast<long>(cam.height))
      continue;
    const std::size_t i = static_cast<std::size_t>(v) * cam.width + static_cast<std::size_t>(u);
    if (x.z < depth[i] || (x.z == depth[i] && s < index[i])) {
      depth[i] = x.z;
      index[i] = s;
    }
  }
  return index;
}

}  // namespace semsuper::tracker
