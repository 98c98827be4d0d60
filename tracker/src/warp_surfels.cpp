#include "semsuper/tracker/warp_surfels.h"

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
static_assert(sizeof(gpu::WarpParams) == 48);
}  // namespace

WarpSurfelsKernel::WarpSurfelsKernel(engine::Context& context)
    : kernel_(context, detail::kernel_desc(KernelId::warp_surfels,
                                           detail::with_uniform({B, B, B, B, B}, {4}),
                                           sizeof(gpu::WarpParams), false)),
      many_(context, detail::kernel_desc(KernelId::warp_surfels_many, {B, B, B, B, B},
                                         sizeof(gpu::WarpParams), false)) {}

void WarpSurfelsKernel::record(engine::Recorder& rec, const SurfelBuffers& surfels,
                               const NodeTables& nodes) const {
  gpu::WarpParams p{};
  p.global = detail::rigid_params(nodes.global);
  p.surfel_count = surfels.count;
  const auto& affines = detail::need(nodes.affines, "warp_surfels", "node affines");
  rec.dispatch(detail::nodes_in_uniform(affines) ? kernel_ : many_,
               {detail::need(surfels.positions, "warp_surfels", "positions"),
                detail::need(surfels.normals, "warp_surfels", "normals"),
                detail::need(surfels.node_ids, "warp_surfels", "node ids"),
                detail::need(surfels.weights, "warp_surfels", "skinning weights"), affines},
               p, {surfels.count, 1, 1});
  rec.barrier();
}

}  // namespace semsuper::tracker
