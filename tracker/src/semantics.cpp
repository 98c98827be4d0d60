// Semantic scores (semantics.h); mirrored by shaders/include/semantics.glsl.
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

}  // namespace semsuper::tracker
