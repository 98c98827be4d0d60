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

void SurfelModel::ensure_spare(std::size_t n) {
  ensure(ctx, spare_positions, n);
  ensure(ctx, spare_normals, n);
  ensure(ctx, spare_colours, n);
  ensure(ctx, spare_weights, n);
  ensure(ctx, spare_node_ids, n);
  ensure(ctx, spare_scores, std::max<std::size_t>(1, n * class_groups));
}

SurfelBuffers SurfelModel::spare_view(std::size_t n) const {
  return {static_cast<std::uint32_t>(n),
          &spare_positions.buffer(),
          &spare_normals.buffer(),
          &spare_colours.buffer(),
          &spare_node_ids.buffer(),
          &spare_weights.buffer(),
          class_groups,
          &spare_scores.buffer()};
}

void SurfelModel::swap_spare(std::size_t n) {
  std::swap(positions, spare_positions);
  std::swap(normals, spare_normals);
  std::swap(colours, spare_colours);
  std::swap(weights, spare_weights);
  std::swap(node_ids, spare_node_ids);
  std::swap(scores, spare_scores);
  count = n;
}

void SurfelModel::reserve(engine::Recorder& rec, std::size_t n) {
  if (capacity() >= n && (class_groups == 0 || scores.count() >= n * class_groups)) return;
  ensure_spare(std::max(n, capacity() * 3 / 2));
  rec.begin();
  const auto copy = [&](const engine::Buffer& from, const engine::Buffer& to, std::size_t bytes) {
    if (bytes) rec.copy(from, to, bytes);
  };
  copy(positions.buffer(), spare_positions.buffer(), count * sizeof(glm::vec4));
  copy(normals.buffer(), spare_normals.buffer(), count * sizeof(glm::vec4));
  copy(colours.buffer(), spare_colours.buffer(), count * sizeof(glm::vec4));
  copy(weights.buffer(), spare_weights.buffer(), count * sizeof(glm::vec4));
  copy(node_ids.buffer(), spare_node_ids.buffer(), count * sizeof(glm::uvec4));
  copy(scores.buffer(), spare_scores.buffer(), count * class_groups * sizeof(glm::vec4));
  rec.barrier();
  rec.submit_and_wait();
  swap_spare(count);
}

void SurfelModel::append(const SurfelArrays& s) {
  if (s.size() == 0) return;
  positions.upload(s.positions, count);
  normals.upload(s.normals, count);
  colours.upload(s.colours, count);
  weights.upload(s.weights, count);
  node_ids.upload(s.node_ids, count);
  if (class_groups > 0) scores.upload(s.scores, count * class_groups);
  count += s.size();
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
  for (const auto& k : rec.kernel_times()) r.kernel_gpu_ms[k.name] += k.gpu_ms;
  r.dispatches += rec.dispatch_count();
}

}  // namespace semsuper::tracker
