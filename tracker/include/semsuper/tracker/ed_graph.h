// Embedded deformation graph (REFERENCE.md section 3): grid nodes on the first frame, 8-neighbour
// edges, cell triangles with their initial areas, node radii, and k = 4 skinning.
#pragma once
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <unordered_map>
#include <vector>

#include "semsuper/tracker/params.h"

namespace semsuper::tracker {

struct EdGraph {
  std::vector<glm::vec3> positions;  ///< g_j, camera frame of the current frame, m
  std::vector<float> radius;         ///< r_j: mean length of the node's edges, m
  std::vector<std::array<std::uint32_t, 2>> edges;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<float> triangle_area;  ///< A_ijk at initialisation, m^2
  /// Regulariser weight per edge / triangle in [0, 1] (empty: all 1). Soft semantic graphs
  /// weigh an edge by exp(-kappa_g JSD(s_j || s_k)), a triangle by its weakest edge's.
  std::vector<float> edge_weight;
  std::vector<float> triangle_weight;
  std::vector<std::uint8_t> labels;  ///< class per node (semantic graphs), else empty
  /// Semantic scores per node (class_groups vec4s each, from the node's pixel), else empty.
  std::uint32_t class_groups = 0;
  std::vector<glm::vec4> scores;
  std::uint32_t step_px = 0;  ///< grid step the graph was built with

  std::size_t size() const { return positions.size(); }
  float edge_w(std::size_t e) const { return edge_weight.empty() ? 1.0f : edge_weight[e]; }
  float triangle_w(std::size_t t) const {
    return triangle_weight.empty() ? 1.0f : triangle_weight[t];
  }
  double mean_edge_length() const;
};

/// Builds the graph on a point map (width x height, w = 1 valid). With a target edge length the
/// grid step is searched (4..96 px) so the mean edge length is closest to it.
/// With `labels` (per pixel) and params.semantic_graph, nodes carry their pixel's class and only
/// nodes of one class are joined.
EdGraph build_ed_graph(std::span<const glm::vec4> points, std::uint32_t width, std::uint32_t height,
                       const GraphParams& params, std::span<const std::uint8_t> labels = {});

/// Graph growth (SurfelWarp-style): new nodes for the pixels in `unreached` (pixel indices into
/// the point map, surfels no node reaches), one per cell of the graph's own grid step (the
/// candidate nearest the cell centre, as at frame 0). Each joins the up to 8 nearest nodes, old
/// or new, within 1.5 x the mean edge length (of its class on a semantic graph); radius = the
/// mean of its edges (else the mean edge length). No triangles: the face term keeps covering
/// the frame-0 mesh. Adds at most `max_nodes - size()` nodes; returns their pixel indices, in
/// node order (callers append the nodes' scores).
std::vector<std::size_t> grow_ed_graph(EdGraph& graph, std::span<const glm::vec4> points,
                                       std::uint32_t width, std::span<const std::size_t> unreached,
                                       std::span<const std::uint8_t> labels, std::size_t max_nodes);

/// k = 4 nearest nodes of a point with weights exp(-d / r_j) normalised to 1. Nodes beyond
/// `reach_factor` x their radius do not count; `valid` is false when no node is in reach.
struct Skinning {
  std::array<std::uint32_t, 4> nodes = {0, 0, 0, 0};
  std::array<float, 4> weights = {0, 0, 0, 0};
  bool valid = false;
};

/// A hash key for a grid cell given by its integer coordinates (floor(p / size) per axis): 21
/// bits an axis. Cells beyond +-2^20, or not finite, share the border cells: the key only
/// prunes, callers decide by exact distances (NodeIndex) or accept a coarser grouping
/// (coarse_space).
std::uint64_t grid_cell_key(const glm::dvec3& cell);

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
  // Cells of the largest reach, hashed: memory goes with the node count, not with the graph's
  // extent (a dense grid over nodes that a diverging solve had flung far apart asked for more
  // memory than there is: std::bad_alloc).
  const EdGraph& graph_;
  double reach_factor_;
  float cell_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells_;
};

}  // namespace semsuper::tracker
