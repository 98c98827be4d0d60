#include "semsuper/tracker/icp_terms.h"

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
static_assert(sizeof(gpu::IcpParams) == 112);
static_assert(sizeof(GpuNode) == 48);
static_assert(sizeof(GpuNodeAffine) == 48);
}  // namespace

IcpTermsKernel::IcpTermsKernel(engine::Context& context)
    : kernel_(context, detail::kernel_desc(
                           KernelId::icp_terms,
                           detail::with_uniform({B, B, B, B, B, I, I, B, B, B, B, B}, {4, 9}),
                           sizeof(gpu::IcpParams), false)),
      many_(context,
            detail::kernel_desc(KernelId::icp_terms_many, {B, B, B, B, B, I, I, B, B, B, B, B},
                                sizeof(gpu::IcpParams), false)) {}

void IcpTermsKernel::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                            const SurfelBuffers& surfels, const NodeTables& nodes,
                            const FrameMaps& frame, std::uint32_t stride, const IcpSettings& s,
                            const engine::Buffer& rows, const engine::Buffer& partials) const {
  if (stride == 0) throw std::invalid_argument("icp_terms: stride must be positive");
  const std::uint32_t surfel_count = surfels.count;
  const auto& positions = detail::need(surfels.positions, "icp_terms", "surfel positions");
  const auto& affines = detail::need(nodes.affines, "icp_terms", "node affines");
  const std::uint32_t n = row_count(surfel_count, stride);
  if (rows.size_bytes() < std::size_t{n} * kIcpRowFloats * 4 ||
      partials.size_bytes() < std::size_t{group_count(n)} * 2 * 4)
    throw std::invalid_argument("icp_terms: row or partial buffers too small for " +
                                std::to_string(n) + " rows");
  gpu::IcpParams p{};
  p.camera = detail::camera_params(camera);
  p.global = detail::rigid_params(nodes.global);
  p.surfel_count = surfel_count;
  p.stride = stride;
  p.row_count = n;
  p.max_distance_m = s.max_distance_m;
  p.min_normal_cos = s.min_normal_cos;
  p.sqrt_weight = s.sqrt_weight;
  p.jsd_scale = s.jsd_scale;
  p.semantic_mode = static_cast<std::uint32_t>(s.semantic);
  const bool semantic = s.semantic != SemanticIcp::none;
  p.class_groups = semantic ? surfels.class_groups : 0;
  if (semantic && (surfels.class_groups == 0 || surfels.class_groups > kMaxClassGroups ||
                   frame.class_groups != surfels.class_groups || !surfels.scores || !frame.scores))
    throw std::invalid_argument(
        "icp_terms: semantic weighting needs 1 or 2 class groups of scores");
  // Unused semantic bindings still need a buffer: the positions stand in (never read).
  const engine::Buffer& ss = semantic ? *surfels.scores : positions;
  const engine::Buffer& fs = semantic ? *frame.scores : positions;
  rec.dispatch(
      detail::nodes_in_uniform(affines) ? kernel_ : many_,
      {positions, detail::need(surfels.normals, "icp_terms", "surfel normals"),
       detail::need(surfels.node_ids, "icp_terms", "node ids"),
       detail::need(surfels.weights, "icp_terms", "skinning weights"),
       detail::need(nodes.nodes, "icp_terms", "nodes"),
       detail::need(frame.points, "icp_terms", "frame points"),
       detail::need(frame.normals, "icp_terms", "frame normals"), rows, partials, affines, ss, fs},
      p, {group_count(n) * kLocalSize, 1, 1});
  rec.barrier();
}

}  // namespace semsuper::tracker
