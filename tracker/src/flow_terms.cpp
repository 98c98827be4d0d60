#include "semsuper/tracker/flow_terms.h"

#include <semsuper/kernel_params.h>

#include <stdexcept>
#include <string>

#include "kernel_setup.h"
#include "semsuper/shaders/kernel_id.h"

namespace semsuper::tracker {

namespace {
using detail::B;
using detail::I;
using shaders::KernelId;
static_assert(sizeof(gpu::FlowTermsParams) == 96);
}  // namespace

FlowTermsKernel::FlowTermsKernel(engine::Context& context)
    : kernel_(context, detail::kernel_desc(KernelId::flow_terms,
                                           detail::with_uniform({B, B, B, B, B, I, B, B}, {3, 4}),
                                           sizeof(gpu::FlowTermsParams), false)),
      many_(context, detail::kernel_desc(KernelId::flow_terms_many, {B, B, B, B, B, I, B, B},
                                         sizeof(gpu::FlowTermsParams), false)) {}

void FlowTermsKernel::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                             const SurfelBuffers& surfels, const NodeTables& nodes,
                             const engine::Image& flow_map, std::uint32_t stride,
                             const FlowSettings& s, const engine::Buffer& rows,
                             const engine::Buffer& partials) const {
  if (stride == 0) throw std::invalid_argument("flow_terms: stride must be positive");
  if (flow_map.width() != camera.width || flow_map.height() != camera.height)
    throw std::invalid_argument("flow_terms: the flow map is not the camera's size");
  const std::uint32_t n = sample_count(surfels.count, stride);
  if (rows.size_bytes() < std::size_t{2} * n * kIcpRowFloats * 4 ||
      partials.size_bytes() < std::size_t{group_count(n)} * 2 * 4)
    throw std::invalid_argument("flow_terms: row or partial buffers too small for " +
                                std::to_string(n) + " samples");
  const char* k = "flow_terms";
  gpu::FlowTermsParams p{};
  p.camera = detail::camera_params(camera);
  p.global = detail::rigid_params(nodes.global);
  p.surfel_count = surfels.count;
  p.stride = stride;
  p.row_count = n;
  p.sqrt_weight = s.sqrt_weight;
  p.huber_px = s.huber_px;
  p.max_depth_gap_rel = s.max_depth_gap_rel;
  const auto& affines = detail::need(nodes.affines, k, "node affines");
  if (n > 0)
    rec.dispatch(detail::nodes_in_uniform(affines) ? kernel_ : many_,
                 {detail::need(surfels.positions, k, "positions"),
                  detail::need(surfels.node_ids, k, "node ids"),
                  detail::need(surfels.weights, k, "skinning weights"),
                  detail::need(nodes.nodes, k, "nodes"), affines, flow_map, rows, partials},
                 p, {group_count(n) * kLocalSize, 1, 1});
  rec.barrier();
}

}  // namespace semsuper::tracker
