#include "semsuper/tracker/frame_attributes.h"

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
static_assert(sizeof(gpu::FrameAttributesParams) == 16);
}  // namespace

FrameAttributesKernel::FrameAttributesKernel(engine::Context& context)
    : kernel_(context, detail::kernel_desc(KernelId::frame_attributes, {I, I, B, I},
                                           sizeof(gpu::FrameAttributesParams), true)) {}

void FrameAttributesKernel::record(engine::Recorder& rec, const engine::Image& points,
                                   const engine::Image& normals, const engine::Buffer& excluded,
                                   const engine::Image& attributes, std::uint32_t border_px,
                                   float focal_px) const {
  if (excluded.size_bytes() < std::size_t{points.width()} * points.height() * 4)
    throw std::invalid_argument("frame_attributes: exclusion mask smaller than the image");
  gpu::FrameAttributesParams p{points.width(), points.height(), border_px, focal_px};
  rec.dispatch(kernel_, {points, normals, excluded, attributes}, p, {p.width, p.height, 1});
  rec.barrier();
}

}  // namespace semsuper::tracker
