#include "semsuper/tracker/morph_terms.h"

#include <semsuper/kernel_params.h>

#include <stdexcept>
#include <string>

#include <algorithm>
#include <bit>
#include "kernel_setup.h"
#include "semsuper/shaders/kernel_id.h"

namespace semsuper::tracker {

namespace {
using detail::B;
using detail::I;
using shaders::KernelId;
static_assert(sizeof(gpu::MorphParams) == 128);
}  // namespace

MorphTermsKernel::MorphTermsKernel(engine::Context& context)
    : kernel_(context,
              detail::kernel_desc(
                  KernelId::morph_terms,
                  detail::with_uniform({B, B, B, B, B, B, B, B, I, I, B, B, I, B, B, B}, {3, 4}),
                  sizeof(gpu::MorphParams), false)),
      many_(context, detail::kernel_desc(KernelId::morph_terms_many,
                                         {B, B, B, B, B, B, B, B, I, I, B, B, I, B, B, B},
                                         sizeof(gpu::MorphParams), false)) {}

void MorphTermsKernel::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                              const SurfelBuffers& surfels, const NodeTables& nodes,
                              const FrameMaps& frame, const engine::Image& nearest0,
                              const engine::Image& nearest1, std::uint32_t stride,
                              const MorphSettings& s, const engine::Buffer& rows,
                              const engine::Buffer& partials, const engine::Buffer& row_pairs,
                              const MorphSamples& samples) const {
  if (stride == 0) throw std::invalid_argument("morph_terms: stride must be positive");
  const std::uint32_t surfel_count = surfels.count, class_groups = surfels.class_groups;
  const char* k = "morph_terms";
  const auto& affines = detail::need(nodes.affines, k, "node affines");
  if (class_groups == 0 || class_groups > kMaxClassGroups)
    throw std::invalid_argument("morph_terms: 1 or 2 class groups of scores needed");
  const std::uint32_t all = sample_count(surfel_count, stride);
  if (samples.list && samples.mark)
    throw std::invalid_argument("morph_terms: a listed dispatch cannot mark");
  if (samples.list && (samples.listed > all || samples.list->size_bytes() < samples.listed * 4u))
    throw std::invalid_argument("morph_terms: " + std::to_string(samples.listed) +
                                " listed samples of " + std::to_string(all) +
                                ", or a list buffer too small");
  if (samples.mark && samples.mark->size_bytes() < std::size_t{all} * 4)
    throw std::invalid_argument("morph_terms: mark buffer too small for " + std::to_string(all) +
                                " samples");
  const std::uint32_t n = samples.list ? samples.listed : all;  // invocations
  if (rows.size_bytes() < std::size_t{2} * n * kIcpRowFloats * 4 ||
      partials.size_bytes() < std::size_t{group_count(n)} * 2 * 4)
    throw std::invalid_argument("morph_terms: row or partial buffers too small for " +
                                std::to_string(n) + " samples");
  gpu::MorphParams p{};
  p.camera = detail::camera_params(camera);
  p.global = detail::rigid_params(nodes.global);
  p.surfel_count = surfel_count;
  p.stride = stride;
  p.row_count = n;
  p.class_groups = class_groups;
  p.sqrt_weight = s.sqrt_weight;
  p.dead_zone_px2 = s.dead_zone_px2;
  p.max_behind_m = s.max_behind_m;
  p.edge_offset_px = s.edge_offset_px;
  p.soft_labels = s.soft_labels ? 1u : 0u;
  p.max_offset_px = s.max_offset_px;
  p.listed = samples.list ? 1u : 0u;
  p.mark = samples.mark ? 1u : 0u;
  p.class_slots = s.class_slots;
  if (row_pairs.size_bytes() < 4) throw std::invalid_argument("morph_terms: no row counter");
  rec.fill(row_pairs, 0u);
  rec.barrier();
  if (n == 0) return;  // an empty list: no rows
  rec.dispatch(
      detail::nodes_in_uniform(affines) ? kernel_ : many_,
      {detail::need(surfels.positions, k, "positions"),
       detail::need(surfels.node_ids, k, "node ids"),
       detail::need(surfels.weights, k, "skinning weights"), detail::need(nodes.nodes, k, "nodes"),
       affines, detail::need(surfels.scores, k, "surfel scores"),
       detail::need(frame.labels, k, "frame labels"),
       detail::need(frame.excluded, k, "exclusion mask"), nearest0, nearest1, rows, partials,
       detail::need(frame.points, k, "frame points"), detail::need(frame.scores, k, "frame scores"),
       row_pairs, samples.list ? *samples.list : (samples.mark ? *samples.mark : row_pairs)},
      p, {group_count(n) * kLocalSize, 1, 1});
  rec.barrier();
}

std::vector<float> MorphTermsKernel::sorted_rows(std::vector<float> rows, std::uint32_t row_pairs) {
  const std::size_t pair = 2 * kIcpRowFloats;
  if (rows.size() < row_pairs * pair)
    throw std::invalid_argument("morph_terms: fewer rows than the counter says");
  std::vector<std::uint32_t> order(row_pairs);
  for (std::uint32_t k = 0; k < row_pairs; ++k) order[k] = k;
  auto index = [&](std::uint32_t k) { return std::bit_cast<std::uint32_t>(rows[k * pair + 2]); };
  std::sort(order.begin(), order.end(),
            [&](std::uint32_t a, std::uint32_t b) { return index(a) < index(b); });
  std::vector<float> out(row_pairs * pair);
  for (std::uint32_t k = 0; k < row_pairs; ++k)
    std::copy_n(&rows[order[k] * pair], pair, &out[k * pair]);
  return out;
}

}  // namespace semsuper::tracker
