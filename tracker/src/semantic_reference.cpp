// CPU references of the semantic kernels: the readable spec, mirrored by the GLSL
// (shaders/include/semantics.glsl, class_boundaries.comp, jump_flood.comp, morph_terms.comp).
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "semsuper/tracker/semantics.h"

namespace semsuper::tracker {

namespace {
float kl_to_mean(const glm::vec4& p, const glm::vec4& m) {
  float s = 0.0f;
  for (int c = 0; c < 4; ++c) s += p[c] * std::log(std::max(p[c], 1e-20f) / std::max(m[c], 1e-20f));
  return s;
}
}  // namespace

float jsd(const ClassScores& a, const ClassScores& b, std::uint32_t groups) {
  float s = 0.0f;
  for (std::uint32_t g = 0; g < groups; ++g) {
    const glm::vec4 m = 0.5f * (a[g] + b[g]);
    s += kl_to_mean(a[g], m) + kl_to_mean(b[g], m);
  }
  return std::max(0.5f * s, 0.0f);
}

void weigh_graph_by_semantics(EdGraph& graph, double kappa) {
  graph.edge_weight.clear();
  graph.triangle_weight.clear();
  if (kappa <= 0 || graph.class_groups == 0 || graph.scores.empty()) return;
  const std::uint32_t G = graph.class_groups;
  auto affinity = [&](std::uint32_t j, std::uint32_t k) {
    ClassScores a{}, b{};
    for (std::uint32_t g = 0; g < G; ++g) {
      a[g] = graph.scores[j * G + g];
      b[g] = graph.scores[k * G + g];
    }
    return static_cast<float>(std::exp(-kappa * jsd(a, b, G)));
  };
  for (const auto& e : graph.edges) graph.edge_weight.push_back(affinity(e[0], e[1]));
  for (const auto& t : graph.triangles)
    graph.triangle_weight.push_back(
        std::min({affinity(t[0], t[1]), affinity(t[1], t[2]), affinity(t[0], t[2])}));
}

double jsd(std::span<const double> a, std::span<const double> b) {
  if (a.size() != b.size()) throw std::invalid_argument("jsd: distributions of different sizes");
  double s = 0.0;
  for (std::size_t c = 0; c < a.size(); ++c) {
    const double m = 0.5 * (a[c] + b[c]);
    if (a[c] > 0) s += 0.5 * a[c] * std::log(a[c] / m);
    if (b[c] > 0) s += 0.5 * b[c] * std::log(b[c] / m);
  }
  return s;
}

std::uint32_t argmax_class(const ClassScores& s, std::uint32_t groups) {
  std::uint32_t best = 0;
  float best_score = s[0].x;
  for (std::uint32_t g = 0; g < groups; ++g)
    for (std::uint32_t c = 0; c < 4; ++c)
      if (s[g][c] > best_score) {
        best_score = s[g][c];
        best = 4 * g + c;
      }
  return best;
}

std::vector<glm::uvec4> class_boundaries_reference(std::span<const std::uint32_t> labels,
                                                   std::uint32_t width, std::uint32_t height,
                                                   std::uint32_t first_class,
                                                   std::uint32_t class_count) {
  std::vector<glm::uvec4> seeds(std::size_t{width} * height, glm::uvec4(kNoSeed));
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; ++x) {
      const std::uint32_t c = labels[std::size_t{y} * width + x];
      const bool boundary = (x > 0 && labels[std::size_t{y} * width + x - 1] != c) ||
                            (x + 1 < width && labels[std::size_t{y} * width + x + 1] != c) ||
                            (y > 0 && labels[std::size_t{y - 1} * width + x] != c) ||
                            (y + 1 < height && labels[std::size_t{y + 1} * width + x] != c);
      if (boundary && c >= first_class && c < first_class + 4 && c < class_count)
        seeds[std::size_t{y} * width + x][static_cast<int>(c - first_class)] = pack_pixel(x, y);
    }
  return seeds;
}

std::vector<glm::uvec4> jump_flood_pass_reference(std::span<const glm::uvec4> src,
                                                  std::uint32_t width, std::uint32_t height,
                                                  int step) {
  std::vector<glm::uvec4> dst(src.size());
  const int W = static_cast<int>(width), H = static_cast<int>(height);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      glm::uvec4 best(kNoSeed);
      glm::ivec4 best_d(std::numeric_limits<int>::max());
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          // Clamped to the image like the shader (an edge texel seen twice: only tie order).
          const int qx = std::clamp(x + step * dx, 0, W - 1),
                    qy = std::clamp(y + step * dy, 0, H - 1);
          const glm::uvec4 cand = src[static_cast<std::size_t>(qy) * width + qx];
          for (int c = 0; c < 4; ++c) {
            if (cand[c] == kNoSeed) continue;
            const glm::ivec2 e = unpack_pixel(cand[c]) - glm::ivec2(x, y);
            const int d = e.x * e.x + e.y * e.y;
            if (d < best_d[c]) {
              best_d[c] = d;
              best[c] = cand[c];
            }
          }
        }
      dst[static_cast<std::size_t>(y) * width + x] = best;
    }
  return dst;
}

std::vector<int> jump_flood_steps(std::uint32_t width, std::uint32_t height,
                                  std::uint32_t max_distance_px) {
  std::uint32_t n = 1;
  while (n < std::max(width, height) && (max_distance_px == 0 || n <= max_distance_px)) n *= 2;
  std::vector<int> steps{1};
  for (std::uint32_t k = n / 2; k >= 1; k /= 2) steps.push_back(static_cast<int>(k));
  return steps;
}

std::vector<glm::uvec4> nearest_boundary_reference(std::span<const std::uint32_t> labels,
                                                   std::uint32_t width, std::uint32_t height,
                                                   std::uint32_t first_class,
                                                   std::uint32_t class_count,
                                                   std::uint32_t max_distance_px) {
  auto seeds = class_boundaries_reference(labels, width, height, first_class, class_count);
  for (int step : jump_flood_steps(width, height, max_distance_px))
    seeds = jump_flood_pass_reference(seeds, width, height, step);
  return seeds;
}

std::vector<glm::uvec4> nearest_boundary_exact(std::span<const std::uint32_t> labels,
                                               std::uint32_t width, std::uint32_t height,
                                               std::uint32_t first_class,
                                               std::uint32_t class_count) {
  const auto seeds = class_boundaries_reference(labels, width, height, first_class, class_count);
  std::array<std::vector<glm::ivec2>, 4> boundary;
  for (const auto& s : seeds)
    for (int c = 0; c < 4; ++c)
      if (s[c] != kNoSeed) boundary[static_cast<std::size_t>(c)].push_back(unpack_pixel(s[c]));
  std::vector<glm::uvec4> out(seeds.size(), glm::uvec4(kNoSeed));
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; ++x)
      for (int c = 0; c < 4; ++c) {
        int best_d = std::numeric_limits<int>::max();
        std::uint32_t best = kNoSeed;
        for (const auto& b : boundary[static_cast<std::size_t>(c)]) {
          const glm::ivec2 e = b - glm::ivec2(static_cast<int>(x), static_cast<int>(y));
          const int d = e.x * e.x + e.y * e.y;
          const std::uint32_t packed =
              pack_pixel(static_cast<std::uint32_t>(b.x), static_cast<std::uint32_t>(b.y));
          if (d < best_d || (d == best_d && packed < best)) {
            best_d = d;
            best = packed;
          }
        }
        out[std::size_t{y} * width + x][c] = best;
      }
  return out;
}

IcpResult morph_terms_reference(const CameraIntrinsics& cam, const Rigid& global,
                                std::span<const GpuNode> nodes, const SurfelArrays& surfels,
                                std::span<const std::uint32_t> labels,
                                std::span<const std::uint32_t> excluded,
                                std::span<const glm::vec4> observed_points,
                                std::span<const glm::vec4> frame_scores,
                                std::span<const std::vector<glm::uvec4>> nearest,
                                std::uint32_t stride, const MorphSettings& st) {
  const std::uint32_t G = surfels.class_groups;
  if (G == 0 || G > kMaxClassGroups || nearest.size() < G ||
      surfels.scores.size() != surfels.size() * G ||
      (st.soft_labels && frame_scores.size() != labels.size() * G))
    throw std::invalid_argument("morph_terms_reference: needs scores and one map per class group");
  const auto count = static_cast<std::uint32_t>(surfels.size());
  const std::uint32_t samples = (count + stride - 1) / stride;
  IcpResult out;
  for (std::uint32_t k = 0; k < samples; ++k) {
    const std::uint32_t i = k * stride;
    ClassScores si{};
    for (std::uint32_t g = 0; g < G; ++g) si[g] = surfels.scores[std::size_t{i} * G + g];
    const std::uint32_t label = argmax_class(si, G);
    // Deep inside its region before the warp (no boundary of its class within the maps'
    // reach): skipped, as the kernel does.
    const glm::vec3 x0(surfels.positions[i]);
    if (x0.z > 1e-4f) {
      const long u0 = std::lround(cam.fx * x0.x / x0.z + cam.cx),
                 v0 = std::lround(cam.fy * x0.y / x0.z + cam.cy);
      if (u0 >= 0 && v0 >= 0 && u0 < static_cast<long>(cam.width) &&
          v0 < static_cast<long>(cam.height)) {
        const std::size_t p0 =
            static_cast<std::size_t>(v0) * cam.width + static_cast<std::size_t>(u0);
        if (nearest[label / 4][p0][static_cast<int>(label % 4)] == kNoSeed && labels[p0] == label)
          continue;
      }
    }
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
    const std::uint32_t seed = nearest[label / 4][p][static_cast<int>(label % 4)];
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
