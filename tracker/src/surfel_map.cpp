// The surfel map's shared host functions (surfel_map.h); mirrored by shaders/include/warp.glsl
// and jacobian_rows.glsl.
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "semsuper/tracker/quaternion.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

void SurfelArrays::resize(std::size_t n) {
  positions.resize(n);
  normals.resize(n);
  colours.resize(n);
  node_ids.resize(n);
  weights.resize(n);
  scores.resize(n * class_groups);
}

GpuNodeAffine node_affine(const GpuNode& node) {
  // R from q / |q| in double, rounded once: the kernels and the references use the same rows.
  const glm::dvec4 q(node.q);
  const glm::dvec3 g(node.g), b(node.b);
  glm::dvec3 col[3];
  for (int c = 0; c < 3; ++c) {
    glm::dvec3 e(0.0);
    e[c] = 1.0;
    col[c] = rotate(q, e);
  }
  const glm::dvec3 t = g + b - (col[0] * g.x + col[1] * g.y + col[2] * g.z);
  GpuNodeAffine a;
  for (int r = 0; r < 3; ++r)
    a.rows[r] = glm::vec4(static_cast<float>(col[0][r]), static_cast<float>(col[1][r]),
                          static_cast<float>(col[2][r]), static_cast<float>(t[r]));
  return a;
}

std::vector<GpuNodeAffine> node_affines(std::span<const GpuNode> nodes) {
  std::vector<GpuNodeAffine> out;
  out.reserve(nodes.size());
  for (const auto& n : nodes) out.push_back(node_affine(n));
  return out;
}

void warp_surfel(const Rigid& global, std::span<const GpuNode> nodes, const glm::vec4& position,
                 const glm::vec4& normal, const glm::uvec4& ids, const glm::vec4& w,
                 glm::vec3& out_position, glm::vec3& out_normal, glm::vec3* pre_global) {
  const glm::vec3 x(position), n(normal);
  glm::vec3 y(0.0f), ny(0.0f);
  for (int k = 0; k < 4; ++k) {
    const GpuNodeAffine a = node_affine(nodes[ids[k]]);
    const glm::vec4 h(x, 1.0f);
    y += w[k] * glm::vec3(glm::dot(a.rows[0], h), glm::dot(a.rows[1], h), glm::dot(a.rows[2], h));
    ny += w[k] * glm::vec3(glm::dot(glm::vec3(a.rows[0]), n), glm::dot(glm::vec3(a.rows[1]), n),
                           glm::dot(glm::vec3(a.rows[2]), n));
  }
  out_position = rotate(global.q, y) + global.t;
  out_normal = glm::normalize(rotate(global.q, ny));
  if (pre_global) *pre_global = y;
}

void write_jacobian_row(float* r, float residual, const glm::vec3& a, const Rigid& global,
                        std::span<const GpuNode> nodes, const glm::vec4& position,
                        const glm::vec3& y, const glm::uvec4& ids, const glm::vec4& weights) {
  r[0] = residual;
  r[1] = 1.0f;
  for (int k = 0; k < 4; ++k) r[4 + k] = std::bit_cast<float>(ids[k]);
  glm::vec3 J[4];
  rotate_jacobian(global.q, y, J);
  for (int c = 0; c < 4; ++c) r[8 + c] = glm::dot(a, J[c]);
  for (int c = 0; c < 3; ++c) r[12 + c] = a[c];
  const glm::vec3 m = rotate(glm::vec4(-global.q.x, -global.q.y, -global.q.z, global.q.w), a);
  for (int k = 0; k < 4; ++k) {
    const GpuNode& nd = nodes[ids[k]];
    rotate_jacobian(nd.q, glm::vec3(position) - glm::vec3(nd.g), J);
    for (int c = 0; c < 4; ++c) r[16 + 8 * k + c] = weights[k] * glm::dot(m, J[c]);
    for (int c = 0; c < 3; ++c) r[20 + 8 * k + c] = weights[k] * m[c];
  }
}

}  // namespace semsuper::tracker
