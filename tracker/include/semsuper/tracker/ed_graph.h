// Embedded deformation graph (REFERENCE.md section 3): grid nodes on the first frame, 8-neighbour
// edges, cell triangles with their initial areas, node radii, and k = 4 skinning.
#pragma once
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "semsuper/tracker/params.h"

namespace semsuper::tracker {

struct EdGraph {
  std::vector<glm::vec3> positions;  ///< g_j, camera frame of the current frame, m
  std::vector<float> radius;         ///< r_j: mean length of the node's edges, m
  std::vector<std::array<std::uint32_t, 2>> edges;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<float> triangle_area;  ///< A_ijk at initialisation, m^2
  std::vector<std::uint8_t> labels;  ///< class per node (semantic graphs), else empty
  /// Semantic scores per node (class_groups vec4s each, from the node's pixel), else empty.
  std::uint32_t class_groups = 0;
  std::vector<glm::vec4> scores;
  std::uint32_t step_px = 0;  ///< grid step the graph was built with

  std::size_t size() const { return positions.size(); }
  double mean_edge_length() const;
};

/// Builds the graph on a point map (width x height, w = 1 valid). With a target edge length the
/// grid step is searched (4..96 px) so the mean edge length is closest to it.
/// With `labels` (per pixel) and params.semantic_graph, nodes carry their pixel's class and only
/// nodes of one class are joined.
EdGraph build_ed_graph(std::span<const glm::vec4> points, std::uint32_t width, std::uint32_t height,
                       const GraphParams& params, std::span<const std::uint8_t> labels = {});

/// k = 4 nearest nodes of a point with weights exp(-d / r_j) normalised to 1. Nodes beyond
/// `reach_factor` x their radius do not count; `valid` is false when no node is in reach.
struct Skinning {
  std::array<std::uint32_t, 4> nodes = {0, 0, 0, 0};
  std::array<float, 4> weights = {0, 0, 0, 0};
  bool valid = false;
};

/// Nearest-node queries on a uniform grid over the node positions.
class NodeIndex {
 public:
  NodeIndex(const EdGraph& graph, double reach_factor);
  /// With label >= 0 on a semantic graph, only nodes of that class count. With `affinity`,
  /// the weights of the 4 nearest are multiplied by affinity(node) before normalising (soft
  /// semantic skinning: exp(-JSD(surfel, node))).
  Skinning skin(const glm::vec3& p, int label = -1,
                const std::function<float(std::uint32_t)>& affinity = {}) const;

 private:
  const EdGraph& graph_;
  double reach_factor_;
  float cell_;
  glm::vec3 origin_{0};
  std::array<int, 3> dims_{1, 1, 1};
  std::vector<std::vector<std::uint32_t>> cells_;
};

}  // namespace semsuper::tracker
