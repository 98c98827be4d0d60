#include "semsuper/tracker/fusion_index_map.h"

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
static_assert(sizeof(gpu::IndexMapParams) == 48);
}  // namespace

FusionIndexMapKernel::FusionIndexMapKernel(engine::Context& context)
    : kernel_(context, detail::kernel_desc(KernelId::fusion_index_map, {B, B, B},
                                           sizeof(gpu::IndexMapParams), false)) {}

void FusionIndexMapKernel::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                                  const SurfelBuffers& surfels, const engine::Buffer& depth_map,
                                  const engine::Buffer& index_map) const {
  const std::uint32_t surfel_count = surfels.count;
  const auto& positions = detail::need(surfels.positions, "fusion_index_map", "positions");
  rec.fill(depth_map, 0xffffffffu);
  rec.fill(index_map, 0xffffffffu);
  rec.barrier();
  gpu::IndexMapParams p{};
  p.camera = detail::camera_params(camera);
  p.surfel_count = surfel_count;
  for (std::uint32_t pass = 0; pass < 2; ++pass) {
    p.pass_index = pass;
    rec.dispatch(kernel_, {positions, depth_map, index_map}, p, {surfel_count, 1, 1});
    rec.barrier();
  }
}

}  // namespace semsuper::tracker
