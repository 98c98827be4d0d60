// CPU reference of morph_terms.comp (shaders/include/morph_terms.glsl): the readable spec.
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "semsuper/tracker/morph_terms.h"
#include "semsuper/tracker/nearest_boundary.h"
#include "semsuper/tracker/semantics.h"

namespace semsuper::tracker {

namespace {

// The nearest boundary pixel of class `label` at pixel p (class_slots: where its map is).
std::uint32_t seed_at(std::span<const std::vector<glm::uvec4>> nearest, std::uint32_t class_slots,
                      std::uint32_t label, std::size_t p) {
  const std::uint32_t slot = label < 8 ? (class_slots >> (4 * label)) & 0xfu : 0xfu;
  if (slot == 0xfu) return kNoSeed;
  if (slot / 4 >= nearest.size())
    throw std::invalid_argument("morph reference: no map for a class's slot");
  return nearest[slot / 4][p][static_cast<int>(slot % 4)];
}

// Deep inside its region before the warp (projected onto its own class, no boundary of the
// class within the maps' reach): no deformation in this frame can give it a term.
bool deep_inside(const CameraIntrinsics& cam, const glm::vec4& position, std::uint32_t label,
                 std::span<const std::uint32_t> labels,
                 std::span<const std::vector<glm::uvec4>> nearest, std::uint32_t class_slots) {
  const glm::vec3 x0(position);
  if (!(x0.z > 1e-4f)) return false;
  const long u0 = std::lround(cam.fx * x0.x / x0.z + cam.cx),
             v0 = std::lround(cam.fy * x0.y / x0.z + cam.cy);
  if (u0 < 0 || v0 < 0 || u0 >= static_cast<long>(cam.width) || v0 >= static_cast<long>(cam.height))
    return false;
  const std::size_t p0 = static_cast<std::size_t>(v0) * cam.width + static_cast<std::size_t>(u0);
  return seed_at(nearest, class_slots, label, p0) == kNoSeed && labels[p0] == label;
}

std::uint32_t label_of(const SurfelArrays& surfels, std::uint32_t i) {
  const std::uint32_t G = surfels.class_groups;
  ClassScores si{};
  for (std::uint32_t g = 0; g < G; ++g) si[g] = surfels.scores[std::size_t{i} * G + g];
  return argmax_class(si, G);
}

}  // namespace

std::vector<std::uint32_t> morph_candidates_reference(
    const CameraIntrinsics& cam, const SurfelArrays& surfels, std::span<const std::uint32_t> labels,
    std::span<const std::vector<glm::uvec4>> nearest, std::uint32_t stride,
    std::uint32_t class_slots) {
  const std::uint32_t G = surfels.class_groups;
  if (G == 0 || G > kMaxClassGroups || nearest.empty() ||
      surfels.scores.size() != surfels.size() * G || stride == 0)
    throw std::invalid_argument(
        "morph_candidates_reference: needs scores and the maps of the slots");
  const auto count = static_cast<std::uint32_t>(surfels.size());
  std::vector<std::uint32_t> out;
  for (std::uint32_t k = 0; k < (count + stride - 1) / stride; ++k)
    if (!deep_inside(cam, surfels.positions[k * stride], label_of(surfels, k * stride), labels,
                     nearest, class_slots))
      out.push_back(k);
  return out;
}

TermRows morph_terms_reference(const CameraIntrinsics& cam, const Rigid& global,
                               std::span<const GpuNode> nodes, const SurfelArrays& surfels,
                               std::span<const std::uint32_t> labels,
                               std::span<const std::uint32_t> excluded,
                               std::span<const glm::vec4> observed_points,
                               std::span<const glm::vec4> frame_scores,
                               std::span<const std::vector<glm::uvec4>> nearest,
                               std::uint32_t stride, const MorphSettings& st) {
  const std::uint32_t G = surfels.class_groups;
  if (G == 0 || G > kMaxClassGroups || nearest.empty() ||
      surfels.scores.size() != surfels.size() * G ||
      (st.soft_labels && frame_scores.size() != labels.size() * G))
    throw std::invalid_argument("morph_terms_reference: needs scores and the maps of the slots");
  const auto count = static_cast<std::uint32_t>(surfels.size());
  const std::uint32_t samples = (count + stride - 1) / stride;
  TermRows out;
  for (std::uint32_t k = 0; k < samples; ++k) {
    const std::uint32_t i = k * stride;
    ClassScores si{};
    for (std::uint32_t g = 0; g < G; ++g) si[g] = surfels.scores[std::size_t{i} * G + g];
    const std::uint32_t label = argmax_class(si, G);
    if (deep_inside(cam, surfels.positions[i], label, labels, nearest, st.class_slots)) continue;
    glm::vec3 pw, nw, y;
    warp_surfel(global, nodes, surfels.positions[i], surfels.normals[i], surfels.node_ids[i],
                surfels.weights[i], pw, nw, &y);
    if (!(pw.z > 1e-4f)) continue;
    const glm::vec2 uv(cam.fx * pw.x / pw.z + cam.cx, cam.fy * pw.y / pw.z + cam.cy);
    const long qx = std::lround(uv.x), qy = std::lround(uv.y);  // GLSL round: half away from 0
    if (qx < 0 || qy < 0 || qx >= static_cast<long>(cam.width) ||
        qy >= static_cast<long>(cam.height))
      continue;
    const std::size_t p = static_cast<std::size_t>(qy) * cam.width + static_cast<std::size_t>(qx);
    const glm::vec4 po = observed_points[p];
    const bool occluded = po.w > 0.5f && pw.z > po.z + st.max_behind_m;
    if (labels[p] == label || excluded[p] != 0 || occluded) continue;
    const std::uint32_t seed = seed_at(nearest, st.class_slots, label, p);
    if (seed == kNoSeed) continue;
    const glm::vec2 e = uv - glm::vec2(unpack_pixel(seed));
    const float len = glm::length(e);
    const glm::vec2 d = e * (std::max(len - st.edge_offset_px, 0.0f) / std::max(len, 1e-6f));
    if (glm::dot(e, e) < st.dead_zone_px2 || len <= st.edge_offset_px || len > st.max_offset_px)
      continue;
    float sw = st.sqrt_weight;
    if (st.soft_labels) {
      const float s_obs = frame_scores[p * G + label / 4][static_cast<int>(label % 4)];
      const float s_own = si[label / 4][static_cast<int>(label % 4)];
      sw *= std::sqrt(std::max(s_own * (1.0f - s_obs), 0.0f));
    }
    const float ru = sw * pw.z / cam.fx * d.x;
    const float rv = sw * pw.z / cam.fy * d.y;
    out.rows.resize(out.rows.size() + 2 * kIcpRowFloats, 0.0f);
    float* row = &out.rows[out.rows.size() - 2 * kIcpRowFloats];
    write_jacobian_row(row, ru, sw * glm::vec3(1.0f, 0.0f, -pw.x / pw.z), global, nodes,
                       surfels.positions[i], y, surfels.node_ids[i], surfels.weights[i]);
    write_jacobian_row(row + kIcpRowFloats, rv, sw * glm::vec3(0.0f, 1.0f, -pw.y / pw.z), global,
                       nodes, surfels.positions[i], y, surfels.node_ids[i], surfels.weights[i]);
    row[2] = row[kIcpRowFloats + 2] = std::bit_cast<float>(k);
    out.cost += static_cast<double>(ru) * ru + static_cast<double>(rv) * rv;
    ++out.count;
  }
  return out;
}

}  // namespace semsuper::tracker
