// CPU reference of warp_surfels.comp.
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "semsuper/tracker/warp_surfels.h"

namespace semsuper::tracker {

void warp_surfels_reference(const Rigid& global, std::span<const GpuNode> nodes, SurfelArrays& s) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    glm::vec3 p, n;
    warp_surfel(global, nodes, s.positions[i], s.normals[i], s.node_ids[i], s.weights[i], p, n);
    s.positions[i] = glm::vec4(p, s.positions[i].w);
    s.normals[i] = glm::vec4(n, s.normals[i].w);
  }
}

}  // namespace semsuper::tracker
