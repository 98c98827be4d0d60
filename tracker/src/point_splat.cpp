// Wrapper of point_splat.comp.
#include "semsuper/tracker/point_splat.h"

#include <semsuper/kernel_params.h>

#include <stdexcept>
#include <string>

#include "kernel_setup.h"
#include "semsuper/shaders/kernel_id.h"

namespace semsuper::tracker {

namespace {
using detail::B;
using shaders::KernelId;
static_assert(sizeof(gpu::PointSplatParams) == 64);
}  // namespace

PointSplatKernel::PointSplatKernel(engine::Context& context, std::uint32_t width,
                                   std::uint32_t height)
    : kernel_(context, detail::kernel_desc(KernelId::point_splat, {B, B, B, B, B, B, B, B},
                                           sizeof(gpu::PointSplatParams), false)),
      width_(width),
      height_(height),
      front_(context, std::max<std::size_t>(std::size_t{width} * height, 1)),
      index_(context, std::max<std::size_t>(std::size_t{width} * height, 1)),
      sum_(context, std::max<std::size_t>(std::size_t{width} * height, 1)),
      count_(context, std::max<std::size_t>(std::size_t{width} * height, 1)),
      out_(context, std::max<std::size_t>(std::size_t{width} * height, 1)) {
  if (width == 0 || height == 0) throw std::invalid_argument("point_splat: empty image");
}

void PointSplatKernel::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                              const PointSplatSettings& settings, std::uint32_t surfel_count,
                              const engine::Buffer& positions, const engine::Buffer& colours,
                              const engine::Buffer* scores, std::uint32_t class_groups) {
  if (camera.width != width_ || camera.height != height_)
    throw std::invalid_argument("point_splat: the camera is " + std::to_string(camera.width) + "x" +
                                std::to_string(camera.height) + ", the kernel " +
                                std::to_string(width_) + "x" + std::to_string(height_));
  if (class_groups > kMaxClassGroups || (class_groups > 0 && !scores))
    throw std::invalid_argument("point_splat: scores need 1 or 2 class groups and a buffer");
  rec.fill(front_.buffer(), 0xffffffffu);
  rec.fill(index_.buffer(), 0xffffffffu);
  rec.fill(sum_.buffer(), 0u);
  rec.fill(count_.buffer(), 0u);
  rec.barrier();
  gpu::PointSplatParams p{};
  p.camera = detail::camera_params(camera);
  p.surfel_count = surfel_count;
  p.class_groups = class_groups;
  p.layer_depth_rel = settings.layer_depth_rel;
  p.near_m = settings.near_m;
  const engine::Buffer& sc = scores ? *scores : colours;  // unread without class groups
  for (std::uint32_t pass = 0; pass < 3; ++pass) {
    p.pass_index = pass;
    const std::uint32_t n = pass == 2 ? width_ * height_ : surfel_count;
    if (n == 0) continue;
    rec.dispatch(kernel_,
                 {positions, colours, sc, front_.buffer(), index_.buffer(), sum_.buffer(),
                  count_.buffer(), out_.buffer()},
                 p, {n, 1, 1});
    rec.barrier();
  }
}

}  // namespace semsuper::tracker
