// CPU reference of icp_terms.comp (shaders/include/icp_terms.glsl): the readable spec.
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "semsuper/tracker/icp_terms.h"
#include "semsuper/tracker/quaternion.h"
#include "semsuper/tracker/semantics.h"

namespace semsuper::tracker {

namespace {
glm::vec4 lerp4(const glm::vec4& a, const glm::vec4& b, float t) {
  return a + (b - a) * t;
}
}  // namespace

TermRows icp_terms_reference(const CameraIntrinsics& cam, const Rigid& global,
                             std::span<const GpuNode> nodes, const SurfelArrays& surfels,
                             std::span<const glm::vec4> obs_points,
                             std::span<const glm::vec4> obs_normals, std::uint32_t stride,
                             const IcpSettings& s, std::span<const glm::vec4> obs_scores) {
  const std::uint32_t G = surfels.class_groups;
  if (s.semantic != SemanticIcp::none &&
      (G == 0 || G > kMaxClassGroups || surfels.scores.size() != surfels.size() * G ||
       obs_scores.size() != obs_points.size() * G))
    throw std::invalid_argument("icp_terms_reference: semantic weighting needs scores");
  const auto count = static_cast<std::uint32_t>(surfels.size());
  const std::uint32_t rows = (count + stride - 1) / stride;
  TermRows out;
  out.rows.assign(std::size_t{rows} * kIcpRowFloats, 0.0f);
  for (std::uint32_t row = 0; row < rows; ++row) {
    const std::uint32_t i = row * stride;
    glm::vec3 pw, nw, y;
    warp_surfel(global, nodes, surfels.positions[i], surfels.normals[i], surfels.node_ids[i],
                surfels.weights[i], pw, nw, &y);
    if (!(pw.z > 1e-4f)) continue;
    const glm::vec2 uv(cam.fx * pw.x / pw.z + cam.cx, cam.fy * pw.y / pw.z + cam.cy);
    const int x0 = static_cast<int>(std::floor(uv.x)), y0 = static_cast<int>(std::floor(uv.y));
    if (x0 < 0 || y0 < 0 || x0 + 1 >= static_cast<int>(cam.width) ||
        y0 + 1 >= static_cast<int>(cam.height))
      continue;
    const glm::vec2 f = uv - glm::vec2(static_cast<float>(x0), static_cast<float>(y0));
    auto at = [&](std::span<const glm::vec4> img, int dx, int dy) {
      return img[static_cast<std::size_t>(y0 + dy) * cam.width + static_cast<std::size_t>(x0 + dx)];
    };
    const glm::vec4 p00 = at(obs_points, 0, 0), p10 = at(obs_points, 1, 0),
                    p01 = at(obs_points, 0, 1), p11 = at(obs_points, 1, 1);
    const glm::vec4 n00 = at(obs_normals, 0, 0), n10 = at(obs_normals, 1, 0),
                    n01 = at(obs_normals, 0, 1), n11 = at(obs_normals, 1, 1);
    if (std::min({p00.w, p10.w, p01.w, p11.w}) <= 0.5f ||
        std::min({n00.w, n10.w, n01.w, n11.w}) <= 0.5f)
      continue;
    const glm::vec3 po(lerp4(lerp4(p00, p10, f.x), lerp4(p01, p11, f.x), f.y));
    const glm::vec3 no =
        glm::normalize(glm::vec3(lerp4(lerp4(n00, n10, f.x), lerp4(n01, n11, f.x), f.y)));
    if (glm::length(pw - po) > s.max_distance_m || glm::dot(nw, no) < s.min_normal_cos) continue;
    float rho = 1.0f;
    if (s.semantic != SemanticIcp::none) {
      ClassScores si{}, so{};
      const std::size_t i00 = static_cast<std::size_t>(y0) * cam.width + x0, i01 = i00 + cam.width;
      for (std::uint32_t g = 0; g < G; ++g) {
        si[g] = surfels.scores[std::size_t{i} * G + g];
        so[g] = lerp4(lerp4(obs_scores[i00 * G + g], obs_scores[(i00 + 1) * G + g], f.x),
                      lerp4(obs_scores[i01 * G + g], obs_scores[(i01 + 1) * G + g], f.x), f.y);
      }
      if (s.semantic == SemanticIcp::same_label) {
        if (argmax_class(si, G) != argmax_class(so, G)) continue;
      } else {
        rho = std::exp(-s.jsd_scale * jsd(si, so, G));
      }
    }
    const float scale = s.sqrt_weight * std::sqrt(rho);
    const float res = scale * glm::dot(no, pw - po);
    write_jacobian_row(&out.rows[std::size_t{row} * kIcpRowFloats], res, scale * no, global, nodes,
                       surfels.positions[i], y, surfels.node_ids[i], surfels.weights[i]);
    out.cost += static_cast<double>(res) * res;
    ++out.count;
  }
  return out;
}

}  // namespace semsuper::tracker
