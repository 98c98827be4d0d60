// Wrapper of the render-loss kernels (render_soft, gaussian_window, ssim_terms, render_grad).
#include <semsuper/kernel_params.h>

#include <stdexcept>
#include <string>

#include "kernel_setup.h"
#include "semsuper/shaders/kernel_id.h"
#include "semsuper/tracker/render_loss.h"

namespace semsuper::tracker {

namespace {
using engine::BindingKind;
using shaders::KernelId;
constexpr BindingKind B = BindingKind::storage_buffer;
static_assert(sizeof(gpu::RenderLossParams) == 64);
constexpr std::uint32_t kTile = 16;  // 2-D kernels run 16 x 16 tiles (kernel_setup.h)
}  // namespace

RenderLossKernels::RenderLossKernels(engine::Context& context, std::uint32_t width,
                                     std::uint32_t height)
    : context_(&context),
      width_(width),
      height_(height),
      buckets_kernel_(context),
      soft_(context, detail::kernel_desc(KernelId::render_soft, {B, B, B, B, B, B, B},
                                         sizeof(gpu::RenderLossParams), true)),
      window_(context, detail::kernel_desc(KernelId::gaussian_window, {B, B, B, B},
                                           sizeof(gpu::RenderLossParams), true)),
      ssim_(context, detail::kernel_desc(KernelId::ssim_terms, {B, B, B, B, B, B},
                                         sizeof(gpu::RenderLossParams), true)),
      grad_kernel_(context, detail::kernel_desc(KernelId::render_grad, {B, B, B, B, B, B, B, B},
                                                sizeof(gpu::RenderLossParams), false)) {
  if (width == 0 || height == 0) throw std::invalid_argument("render loss: empty image");
  const std::size_t n = std::size_t{width} * height;
  depth_map_ = engine::TypedBuffer<std::uint32_t>(context, n);
  buckets_ = engine::TypedBuffer<std::uint32_t>(context, n);
  for (auto* b :
       {&stats0_, &stats1_, &pixel_, &tmp0_, &tmp1_, &mu0_, &mu1_, &coef0_, &coef1_, &g0_, &g1_})
    *b = engine::TypedBuffer<glm::vec4>(context, n);
  ssim_image_ = engine::TypedBuffer<float>(context, n);
  groups_ = ((width + kTile - 1) / kTile) * ((height + kTile - 1) / kTile);
  partials_ = engine::TypedBuffer<float>(context, 2 * std::size_t{groups_});
}

void RenderLossKernels::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                               const RenderLossSettings& s, std::uint32_t surfel_count,
                               const engine::Buffer& positions, const engine::Buffer& grey,
                               const engine::Buffer& image) {
  if (camera.width != width_ || camera.height != height_)
    throw std::invalid_argument("render loss: the camera is not the kernels' size");
  if (grad_.count() < std::max<std::size_t>(surfel_count, 1))
    grad_ = engine::TypedBuffer<glm::vec4>(*context_, std::max<std::size_t>(surfel_count, 1));
  gpu::RenderLossParams p{};
  p.camera = detail::camera_params(camera);
  p.surfel_count = surfel_count;
  p.sigma_px = s.sigma_px;
  p.depth_window_m = s.depth_window_m;
  p.window_radius = s.window_radius;
  p.window_sigma = s.window_sigma;
  p.c1 = s.c1;
  p.c2 = s.c2;
  const engine::Extent3 pixels{width_, height_, 1};
  buckets_kernel_.record(rec, camera, surfel_count, positions, depth_map_.buffer(),
                         buckets_.buffer());
  rec.dispatch(soft_,
               {positions, grey, buckets_.buffer(), image, stats0_.buffer(), stats1_.buffer(),
                pixel_.buffer()},
               p, pixels);
  rec.barrier();
  auto window = [&](const engine::Buffer& a, const engine::Buffer& b, const engine::Buffer& out_a,
                    const engine::Buffer& out_b) {
    p.direction = 0;
    rec.dispatch(window_, {a, b, tmp0_.buffer(), tmp1_.buffer()}, p, pixels);
    rec.barrier();
    p.direction = 1;
    rec.dispatch(window_, {tmp0_.buffer(), tmp1_.buffer(), out_a, out_b}, p, pixels);
    rec.barrier();
  };
  window(stats0_.buffer(), stats1_.buffer(), mu0_.buffer(), mu1_.buffer());
  rec.dispatch(ssim_,
               {mu0_.buffer(), mu1_.buffer(), coef0_.buffer(), coef1_.buffer(),
                ssim_image_.buffer(), partials_.buffer()},
               p, pixels);
  rec.barrier();
  window(coef0_.buffer(), coef1_.buffer(), g0_.buffer(), g1_.buffer());
  if (surfel_count > 0)
    rec.dispatch(grad_kernel_,
                 {positions, grey, buckets_.buffer(), image, pixel_.buffer(), g0_.buffer(),
                  g1_.buffer(), grad_.buffer()},
                 p, {surfel_count, 1, 1});
  rec.barrier();
}

RenderLossKernels::Result RenderLossKernels::download(std::uint32_t surfel_count) const {
  Result r;
  const auto part = partials_.download();
  double sum = 0, count = 0;
  for (std::size_t g = 0; g < groups_; ++g) {  // in index order: deterministic
    sum += part[2 * g];
    count += part[2 * g + 1];
  }
  r.scored = static_cast<std::size_t>(count + 0.5);
  r.loss = r.scored ? sum / count : 0.0;
  r.gradients = grad_.download();
  r.gradients.resize(surfel_count);
  const float scale = r.scored ? static_cast<float>(1.0 / count) : 0.0f;
  for (auto& g : r.gradients) g *= scale;
  r.ssim = ssim_image_.download();
  r.pixels = pixel_.download();
  return r;
}

}  // namespace semsuper::tracker
