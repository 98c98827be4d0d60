// Semantic scores (REFERENCE.md sections 2-4, paper section III-C): the Jensen-Shannon divergence
// (natural log, in [0, ln 2]) that weighs ICP pairs, skinning and graph edges, and argmax labels.
// Scores are ClassScores (surfel_map.h): up to 8 classes as 2 groups of 4.
#pragma once
#include <cstdint>
#include <span>

#include "semsuper/tracker/ed_graph.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

/// JSD(a || b) over `groups` vec4s, natural log, 0 log 0 = 0 (mirrors semantics.glsl).
float jsd(const ClassScores& a, const ClassScores& b, std::uint32_t groups);
/// The same on plain vectors of equal length, in double: the readable definition.
double jsd(std::span<const double> a, std::span<const double> b);
/// Soft semantic graph: edge weights exp(-kappa JSD(s_j || s_k)) of the nodes' scores, triangle
/// weights the smallest of their three node pairs' (a soft version of NoSoftLabel's
/// class-restricted edges). Needs graph.scores; kappa 0 clears the weights (all 1).
void weigh_graph_by_semantics(EdGraph& graph, double kappa);
/// The first class with the highest score.
std::uint32_t argmax_class(const ClassScores& s, std::uint32_t groups);

}  // namespace semsuper::tracker
