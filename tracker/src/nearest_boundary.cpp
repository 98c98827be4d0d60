#include "semsuper/tracker/nearest_boundary.h"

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
static_assert(sizeof(gpu::BoundaryParams) == 16);
static_assert(sizeof(gpu::JumpFloodParams) == 16);
}  // namespace

NearestBoundaryKernel::NearestBoundaryKernel(engine::Context& context, std::uint32_t width,
                                             std::uint32_t height, std::uint32_t max_distance_px)
    : seeds_kernel_(context, detail::kernel_desc(KernelId::class_boundaries, {B, I},
                                                 sizeof(gpu::BoundaryParams), true)),
      flood_kernel_(context, detail::kernel_desc(KernelId::jump_flood, {I, I},
                                                 sizeof(gpu::JumpFloodParams), true)),
      width_(width),
      height_(height),
      steps_(jump_flood_steps(width, height, max_distance_px)) {
  if (width == 0 || height == 0 || width > 65535 || height > 65534)
    throw std::invalid_argument("nearest boundary maps: image size " + std::to_string(width) + "x" +
                                std::to_string(height) + " outside 1..65535");
  for (auto& group : images_)
    for (auto& img : group)
      img = engine::Image(context, width, height, engine::ImageFormat::rgba32ui);
}

void NearestBoundaryKernel::record(engine::Recorder& rec, const engine::Buffer& labels,
                                   std::uint32_t class_count) {
  if (class_count == 0 || class_count > kMaxClasses)
    throw std::invalid_argument("nearest boundary maps: " + std::to_string(class_count) +
                                " classes (1.." + std::to_string(kMaxClasses) + " supported)");
  record(rec, labels, ClassSlots::all(class_count));
}

void NearestBoundaryKernel::record(engine::Recorder& rec, const engine::Buffer& labels,
                                   const ClassSlots& slots) {
  if (slots.groups > kMaxClassGroups)
    throw std::invalid_argument("nearest boundary maps: more than 8 classes held");
  if (labels.size_bytes() < std::size_t{width_} * height_ * 4)
    throw std::invalid_argument("nearest boundary maps: label buffer smaller than the image");
  // After pass k (the seeds kernel is pass 0, steps_[0] = 1) the maps are in image k % 2.
  for (std::uint32_t g = 0; g < slots.groups; ++g) {
    gpu::BoundaryParams bp{width_, height_, g, slots.packed};
    rec.dispatch(seeds_kernel_, {labels, images_[g][0]}, bp, {width_, height_, 1});
    rec.barrier();
    for (std::size_t k = 1; k < steps_.size(); ++k) {
      gpu::JumpFloodParams jp{width_, height_, steps_[k], 0};
      rec.dispatch(flood_kernel_, {images_[g][(k + 1) % 2], images_[g][k % 2]}, jp,
                   {width_, height_, 1});
      rec.barrier();
    }
  }
}

const engine::Image& NearestBoundaryKernel::result(std::uint32_t group) const {
  if (group >= kMaxClassGroups) throw std::out_of_range("nearest boundary maps: class group");
  return images_[group][(steps_.size() - 1) % 2];
}

}  // namespace semsuper::tracker
