#include "surfel_model.h"

#include <algorithm>

#include "terms/energy_term.h"

namespace semsuper::tracker {

void SurfelModel::upload(const SurfelArrays& s) {
  count = s.size();
  ensure(ctx, positions, count);
  ensure(ctx, normals, count);
  ensure(ctx, colours, count);
  ensure(ctx, weights, count);
  ensure(ctx, node_ids, count);
  positions.upload(s.positions);
  normals.upload(s.normals);
  colours.upload(s.colours);
  weights.upload(s.weights);
  node_ids.upload(s.node_ids);
  if (class_groups > 0) {
    ensure(ctx, scores, count * class_groups);
    scores.upload(s.scores);
  }
}

SurfelArrays SurfelModel::download() const {
  SurfelArrays s;
  auto take = [&](const auto& b, auto& v) {
    auto all = b.download();
    all.resize(count);
    v = std::move(all);
  };
  take(positions, s.positions);
  take(normals, s.normals);
  take(colours, s.colours);
  take(weights, s.weights);
  take(node_ids, s.node_ids);
  s.class_groups = class_groups;
  if (class_groups > 0) {
    auto all = scores.download();
    all.resize(count * class_groups);
    s.scores = std::move(all);
  }
  return s;
}

SurfelBuffers SurfelModel::view() const {
  return {static_cast<std::uint32_t>(count),
          &positions.buffer(),
          &normals.buffer(),
          &colours.buffer(),
          &node_ids.buffer(),
          &weights.buffer(),
          class_groups,
          &scores.buffer()};
}

void SurfelModel::resize_node_tables() {
  nodes = engine::TypedBuffer<GpuNode>(ctx, std::max<std::size_t>(1, graph.size()));
  affines = engine::TypedBuffer<GpuNodeAffine>(ctx, std::max<std::size_t>(1, graph.size()));
}

ClassScores FrameSemantics::at(std::size_t i, std::uint32_t groups,
                               std::uint32_t class_count) const {
  ClassScores sc{};
  if (present) {
    for (std::uint32_t g = 0; g < groups; ++g) sc[g] = scores[i * groups + g];
  } else {  // a frame without semantics: uniform over the model's classes
    for (std::uint32_t c = 0; c < class_count; ++c)
      sc[c / 4][static_cast<int>(c % 4)] = 1.0f / static_cast<float>(class_count);
  }
  return sc;
}

void collect_gpu(const engine::Recorder& rec, FrameResult& r) {
  for (const auto& st : rec.stage_times()) r.gpu_ms[st.name] += st.gpu_ms;
  r.dispatches += rec.dispatch_count();
}

}  // namespace semsuper::tracker
