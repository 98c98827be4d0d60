// The tracker's state between frames (implementation detail of tracker/): the surfel model on
// the device with its stable ids and the ED graph, and the host side of one frame's semantics.
#pragma once
#include <glm/vec4.hpp>

#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/context.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/ed_graph.h"
#include "semsuper/tracker/surfel_map.h"
#include "semsuper/tracker/tracker.h"

namespace semsuper::tracker {

struct SurfelModel {
  explicit SurfelModel(engine::Context& context) : ctx(context), scores(context, 1) {}
  engine::Context& ctx;
  std::size_t count = 0;
  std::uint32_t class_groups = 0;  ///< fixed by the first frame with semantics
  engine::TypedBuffer<glm::vec4> positions, normals, colours, weights, scores;
  engine::TypedBuffer<glm::uvec4> node_ids;
  std::vector<std::int64_t> ids;  ///< stable id per surfel index (ascending)
  std::int64_t next_id = 0;
  EdGraph graph;
  engine::TypedBuffer<GpuNode> nodes;  ///< the node tables of the deformation being evaluated
  engine::TypedBuffer<GpuNodeAffine> affines;

  /// The buffers fusion compacts the model into (fusion_compact), then swaps with the model's.
  engine::TypedBuffer<glm::vec4> spare_positions, spare_normals, spare_colours, spare_weights,
      spare_scores;
  engine::TypedBuffer<glm::uvec4> spare_node_ids;

  void upload(const SurfelArrays& s);
  SurfelArrays download() const;
  SurfelBuffers view() const;
  /// Room for n surfels in the spare buffers (their contents are not kept when they grow), and
  /// their view with `n` surfels.
  void ensure_spare(std::size_t n);
  SurfelBuffers spare_view(std::size_t n) const;
  /// The spare buffers become the model's (holding `n` surfels), the model's the spare ones.
  void swap_spare(std::size_t n);
  /// Surfels the model's buffers hold without growing.
  std::size_t capacity() const { return positions.count(); }
  /// Room for n surfels, keeping the model: a device copy into larger buffers when needed.
  void reserve(engine::Recorder& rec, std::size_t n);
  /// `s` appended after the `count` surfels (room reserved): only the new surfels are uploaded.
  void append(const SurfelArrays& s);
  /// Node tables sized for the graph (after it was built or grew).
  void resize_node_tables();
};

/// One frame's semantics on the host (ingest): scores interleaved as the kernels read them
/// (class_groups vec4s per pixel) and labels (argmax where only scores were given). Views of
/// the frame's device buffers where the host reads them in place, else of a host copy; valid
/// until the next frame's ingest.
struct FrameSemantics {
  bool present = false;
  std::span<const glm::vec4> scores;
  std::span<const std::uint32_t> labels;
  /// Pixel i's scores; uniform over the model's classes for a frame without semantics.
  ClassScores at(std::size_t i, std::uint32_t groups, std::uint32_t class_count) const;
};

/// Adds the recorder's stage times and dispatch count of its last submission to `r`.
void collect_gpu(const engine::Recorder& rec, FrameResult& r);

}  // namespace semsuper::tracker
