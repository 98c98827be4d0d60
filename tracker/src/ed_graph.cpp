#include "semsuper/tracker/ed_graph.h"

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>

namespace semsuper::tracker {

double EdGraph::mean_edge_length() const {
  if (edges.empty()) return 0.0;
  double sum = 0;
  for (const auto& e : edges) sum += glm::length(positions[e[0]] - positions[e[1]]);
  return sum / static_cast<double>(edges.size());
}

namespace {

EdGraph build_with_step(std::span<const glm::vec4> points, std::uint32_t w, std::uint32_t h,
                        std::uint32_t step, double max_stretch,
                        std::span<const std::uint8_t> labels) {
  EdGraph g;
  g.step_px = step;
  const std::uint32_t gw = (w + step - 1) / step, gh = (h + step - 1) / step;
  std::vector<std::int64_t> node_at(std::size_t{gw} * gh, -1);
  // A node per grid cell centre, at the nearest valid pixel within half a step.
  const int half = static_cast<int>(step / 2);
  for (std::uint32_t gy = 0; gy < gh; ++gy)
    for (std::uint32_t gx = 0; gx < gw; ++gx) {
      const int cx = static_cast<int>(std::min(w - 1, gx * step + step / 2));
      const int cy = static_cast<int>(std::min(h - 1, gy * step + step / 2));
      int best = -1, best_d = std::numeric_limits<int>::max();
      for (int dy = -half; dy <= half; ++dy)
        for (int dx = -half; dx <= half; ++dx) {
          const int x = cx + dx, y = cy + dy;
          if (x < 0 || y < 0 || x >= static_cast<int>(w) || y >= static_cast<int>(h)) continue;
          const auto i = static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x);
          if (points[i].w > 0.5f && dx * dx + dy * dy < best_d) {
            best_d = dx * dx + dy * dy;
            best = static_cast<int>(i);
          }
        }
      if (best < 0) continue;
      node_at[std::size_t{gy} * gw + gx] = static_cast<std::int64_t>(g.positions.size());
      g.positions.push_back(glm::vec3(points[static_cast<std::size_t>(best)]));
      if (!labels.empty()) g.labels.push_back(labels[static_cast<std::size_t>(best)]);
    }
  // 8-neighbour edges (each once: right, down, both diagonals), cut across depth jumps.
  std::vector<std::array<std::uint32_t, 2>> candidates;
  auto node = [&](std::uint32_t gx, std::uint32_t gy) -> std::int64_t {
    return gx < gw && gy < gh ? node_at[std::size_t{gy} * gw + gx] : -1;
  };
  for (std::uint32_t gy = 0; gy < gh; ++gy)
    for (std::uint32_t gx = 0; gx < gw; ++gx) {
      const auto a = node(gx, gy);
      if (a < 0) continue;
      const std::int64_t nb[4] = {node(gx + 1, gy), node(gx, gy + 1), node(gx + 1, gy + 1),
                                  gx > 0 ? node(gx - 1, gy + 1) : -1};
      for (auto b : nb)
        if (b >= 0)
          candidates.push_back({static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b)});
    }
  std::vector<float> lengths;
  for (const auto& e : candidates)
    lengths.push_back(glm::length(g.positions[e[0]] - g.positions[e[1]]));
  std::vector<float> sorted = lengths;
  std::sort(sorted.begin(), sorted.end());
  const float median = sorted.empty() ? 0.0f : sorted[sorted.size() / 2];
  const float limit = static_cast<float>(max_stretch) * median;
  auto same_class = [&](std::uint32_t a, std::uint32_t b) {
    return g.labels.empty() || g.labels[a] == g.labels[b];
  };
  auto connected = [&](std::uint32_t a, std::uint32_t b) {
    return glm::length(g.positions[a] - g.positions[b]) <= limit && same_class(a, b);
  };
  for (std::size_t i = 0; i < candidates.size(); ++i)
    if (lengths[i] <= limit && same_class(candidates[i][0], candidates[i][1]))
      g.edges.push_back(candidates[i]);
  // Two triangles per grid cell whose three vertices are nodes joined by edges.
  for (std::uint32_t gy = 0; gy + 1 < gh; ++gy)
    for (std::uint32_t gx = 0; gx + 1 < gw; ++gx) {
      const auto a = node(gx, gy), b = node(gx + 1, gy), c = node(gx, gy + 1),
                 d = node(gx + 1, gy + 1);
      auto add = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
        if (i < 0 || j < 0 || k < 0) return;
        const auto ui = static_cast<std::uint32_t>(i), uj = static_cast<std::uint32_t>(j),
                   uk = static_cast<std::uint32_t>(k);
        if (!connected(ui, uj) || !connected(ui, uk) || !connected(uj, uk)) return;
        g.triangles.push_back({ui, uj, uk});
        g.triangle_area.push_back(0.5f *
                                  glm::length(glm::cross(g.positions[uj] - g.positions[ui],
                                                         g.positions[uk] - g.positions[ui])));
      };
      add(a, b, d);
      add(a, d, c);
    }
  // Node radius: mean length of its edges (isolated nodes: the median edge length).
  std::vector<double> sum(g.size(), 0.0);
  std::vector<int> count(g.size(), 0);
  for (const auto& e : g.edges) {
    const double l = glm::length(g.positions[e[0]] - g.positions[e[1]]);
    for (auto v : e) {
      sum[v] += l;
      ++count[v];
    }
  }
  g.radius.resize(g.size());
  for (std::size_t i = 0; i < g.size(); ++i)
    g.radius[i] = count[i] ? static_cast<float>(sum[i] / count[i]) : std::max(median, 1e-4f);
  return g;
}

}  // namespace

EdGraph build_ed_graph(std::span<const glm::vec4> points, std::uint32_t width, std::uint32_t height,
                       const GraphParams& params, std::span<const std::uint8_t> pixel_labels) {
  const auto labels = params.semantic_graph ? pixel_labels : std::span<const std::uint8_t>{};
  if (params.fixed_step_px > 0)
    return build_with_step(points, width, height, params.fixed_step_px, params.max_edge_stretch,
                           labels);
  EdGraph best;
  double best_error = std::numeric_limits<double>::infinity();
  for (std::uint32_t step = 4; step <= 96; step += (step < 16 ? 1 : 2)) {
    EdGraph g = build_with_step(points, width, height, step, params.max_edge_stretch, labels);
    if (g.edges.empty()) continue;
    const double error = std::abs(g.mean_edge_length() - params.target_edge_length_m);
    if (error < best_error) {
      best_error = error;
      best = std::move(g);
    }
  }
  if (best.positions.empty())
    best = build_with_step(points, width, height, 8, params.max_edge_stretch, labels);
  return best;
}

std::uint64_t grid_cell_key(const glm::dvec3& cell) {
  constexpr double kHalf = 1 << 20;
  std::uint64_t key = 0;
  for (int a = 0; a < 3; ++a) {
    const double v = cell[a];
    const double c = std::isfinite(v) ? std::clamp(v, -kHalf, kHalf - 1) : kHalf - 1;
    key = (key << 21) | static_cast<std::uint64_t>(c + kHalf);
  }
  return key;
}

NodeIndex::NodeIndex(const EdGraph& graph, double reach_factor)
    : graph_(graph), reach_factor_(reach_factor) {
  float max_radius = 1e-4f;
  for (float r : graph.radius)
    if (std::isfinite(r)) max_radius = std::max(max_radius, r);
  cell_ = static_cast<float>(reach_factor) * max_radius;
  for (std::uint32_t i = 0; i < graph.positions.size(); ++i)
    cells_[grid_cell_key(glm::floor(glm::dvec3(graph.positions[i]) / double{cell_}))].push_back(i);
}

std::vector<std::size_t> grow_ed_graph(EdGraph& g, std::span<const glm::vec4> points,
                                       std::uint32_t width, std::span<const std::size_t> unreached,
                                       std::span<const std::uint8_t> labels,
                                       std::size_t max_nodes) {
  std::vector<std::size_t> added;
  if (unreached.empty() || g.size() >= max_nodes || width == 0) return added;
  const std::uint32_t step = std::max<std::uint32_t>(g.step_px, 4);
  // Per grid cell, the unreached pixel nearest its centre (ties: the lower pixel index).
  std::map<std::size_t, std::pair<long, std::size_t>> best;  // cell -> (squared distance, pixel)
  for (const std::size_t i : unreached) {
    if (!(points[i].w > 0.5f)) continue;
    const auto x = static_cast<long>(i % width), y = static_cast<long>(i / width);
    const long cx = (x / step) * step + step / 2, cy = (y / step) * step + step / 2;
    const std::size_t cell = static_cast<std::size_t>(y / step) * ((width + step - 1) / step) +
                             static_cast<std::size_t>(x / step);
    const std::pair<long, std::size_t> cand{(x - cx) * (x - cx) + (y - cy) * (y - cy), i};
    auto [it, inserted] = best.try_emplace(cell, cand);
    if (!inserted && cand < it->second) it->second = cand;
  }
  const double mean_edge = g.edges.empty() ? 0.005 : g.mean_edge_length();
  const float link = static_cast<float>(1.5 * mean_edge);
  const std::size_t first_new = g.size();
  for (const auto& [cell, c] : best) {
    if (g.size() >= max_nodes) break;
    g.positions.push_back(glm::vec3(points[c.second]));
    if (!g.labels.empty()) g.labels.push_back(labels.empty() ? 0 : labels[c.second]);
    added.push_back(c.second);
  }
  // Edges from each new node to its nearest nodes in reach (each pair once).
  std::vector<double> sum(g.size(), 0.0);
  std::vector<int> count(g.size(), 0);
  for (std::size_t a = first_new; a < g.size(); ++a) {
    std::vector<std::pair<float, std::uint32_t>> near;
    for (std::uint32_t b = 0; b < g.size(); ++b) {
      if (b == a || (b >= first_new && b > a)) continue;  // new-new pairs from the later node
      if (!g.labels.empty() && g.labels[a] != g.labels[b]) continue;
      const float d = glm::length(g.positions[a] - g.positions[b]);
      if (d <= link) near.emplace_back(d, b);
    }
    std::sort(near.begin(), near.end());
    if (near.size() > 8) near.resize(8);
    for (const auto& [d, b] : near) {
      g.edges.push_back({b, static_cast<std::uint32_t>(a)});
      sum[a] += d;
      ++count[a];
    }
  }
  for (std::size_t a = first_new; a < g.size(); ++a)
    g.radius.push_back(count[a] ? static_cast<float>(sum[a] / count[a])
                                : static_cast<float>(mean_edge));
  return added;
}

Skinning NodeIndex::skin(const glm::vec3& p, int label,
                         const std::function<float(std::uint32_t)>& affinity) const {
  const bool by_class = label >= 0 && !graph_.labels.empty();
  Skinning s;
  if (graph_.positions.empty()) return s;
  // The 4 nearest nodes among the 27 cells around p (cell size = the largest reach).
  std::array<std::pair<float, std::uint32_t>, 4> best;
  best.fill({std::numeric_limits<float>::infinity(), 0});
  const glm::dvec3 c = glm::floor(glm::dvec3(p) / double{cell_});
  std::array<std::uint64_t, 27> seen;  // neighbours past the key's range share a key: once each
  std::size_t visited = 0;
  for (int z = -1; z <= 1; ++z)
    for (int y = -1; y <= 1; ++y)
      for (int x = -1; x <= 1; ++x) {
        const std::uint64_t key = grid_cell_key(c + glm::dvec3(x, y, z));
        if (std::find(seen.begin(), seen.begin() + visited, key) != seen.begin() + visited)
          continue;
        seen[visited++] = key;
        const auto cell = cells_.find(key);
        if (cell == cells_.end()) continue;
        for (auto j : cell->second) {
          const float d = glm::length(p - graph_.positions[j]);
          if (!(d <= static_cast<float>(reach_factor_) * graph_.radius[j])) continue;
          if (by_class && graph_.labels[j] != label) continue;
          // Insert keeping ascending (distance, index): deterministic under ties.
          std::pair<float, std::uint32_t> cand{d, j};
          for (auto& b : best)
            if (cand < b) std::swap(cand, b);
        }
      }
  if (!std::isfinite(best[0].first)) return s;
  double total = 0;
  for (int k = 0; k < 4; ++k) {
    const bool found = std::isfinite(best[k].first);
    s.nodes[k] = found ? best[k].second : best[0].second;
    double w = found ? std::exp(-best[k].first / graph_.radius[best[k].second]) : 0.0;
    if (found && affinity) w *= affinity(best[k].second);
    s.weights[k] = static_cast<float>(w);
    total += w;
  }
  if (!(total > 0)) return s;
  for (auto& w : s.weights) w = static_cast<float>(w / total);
  s.valid = true;
  return s;
}

}  // namespace semsuper::tracker
