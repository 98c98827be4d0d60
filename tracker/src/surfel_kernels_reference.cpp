// CPU references of the surfel kernels: the readable spec, mirrored by the GLSL.
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>

#include "semsuper/tracker/quaternion.h"
#include "semsuper/tracker/semantics.h"
#include "semsuper/tracker/surfel_kernels.h"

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

namespace {
glm::vec4 lerp4(const glm::vec4& a, const glm::vec4& b, float t) {
  return a + (b - a) * t;
}
}  // namespace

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

IcpResult icp_terms_reference(const CameraIntrinsics& cam, const Rigid& global,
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
  IcpResult out;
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

void warp_surfels_reference(const Rigid& global, std::span<const GpuNode> nodes, SurfelArrays& s) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    glm::vec3 p, n;
    warp_surfel(global, nodes, s.positions[i], s.normals[i], s.node_ids[i], s.weights[i], p, n);
    s.positions[i] = glm::vec4(p, s.positions[i].w);
    s.normals[i] = glm::vec4(n, s.normals[i].w);
  }
}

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
          sf.colours[s] =
              glm::vec4((c * glm::vec3(sf.colours[s]) + c_new * glm::vec3(colours[i])) / total,
                        static_cast<float>(frame));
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
