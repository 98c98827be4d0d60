// Wrapper of the render-loss kernels (render_soft, gaussian_window, ssim_terms, render_grad).
#include <semsuper/kernel_params.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <tuple>

#include "kernel_setup.h"
#include "semsuper/shaders/kernel_id.h"
#include "semsuper/tracker/render_loss.h"

namespace semsuper::tracker {

namespace {
using detail::B;
using detail::I;
using shaders::KernelId;
static_assert(sizeof(gpu::RenderLossParams) == 64 && sizeof(gpu::RenderRowsParams) == 96);
constexpr std::uint32_t kTile = 16;  // 2-D kernels run 16 x 16 tiles (kernel_setup.h)
}  // namespace

RenderLossKernels::RenderLossKernels(engine::Context& context, std::uint32_t width,
                                     std::uint32_t height)
    : context_(&context),
      width_(width),
      height_(height),
      buckets_kernel_(context),
      bucket_surfels_kernel_(context, detail::kernel_desc(KernelId::render_buckets, {B, B, B, I},
                                                          sizeof(gpu::RenderLossParams), true)),
      soft_(context, detail::kernel_desc(KernelId::render_soft, {I, B, I, I, I},
                                         sizeof(gpu::RenderLossParams), true)),
      window_(context, detail::kernel_desc(KernelId::gaussian_window, {I, I, I, I, B},
                                           sizeof(gpu::RenderLossParams), true)),
      ssim_(context, detail::kernel_desc(KernelId::ssim_terms, {I, I, I, I, B, B},
                                         sizeof(gpu::RenderLossParams), true)),
      adjoint_kernel_(context, detail::kernel_desc(KernelId::render_adjoint, {I, B, I, I, I},
                                                   sizeof(gpu::RenderLossParams), true)),
      grad_kernel_(context, detail::kernel_desc(KernelId::render_grad, {B, B, B, I, B},
                                                sizeof(gpu::RenderLossParams), false)) {
  if (width == 0 || height == 0) throw std::invalid_argument("render loss: empty image");
  const std::size_t n = std::size_t{width} * height;
  depth_map_ = engine::TypedBuffer<std::uint32_t>(context, n);
  buckets_ = engine::TypedBuffer<std::uint32_t>(context, n);
  for (auto* img : {&bucket_surfels_, &stats0_, &stats1_, &pixel_, &tmp0_, &tmp1_, &mu0_, &mu1_,
                    &coef0_, &coef1_, &g0_, &g1_, &adjoint_})
    *img = engine::Image(context, width, height, engine::ImageFormat::rgba32f);
  ssim_image_ = engine::TypedBuffer<float>(context, n);
  taps_ = engine::TypedBuffer<float>(context, 64);
  groups_ = ((width + kTile - 1) / kTile) * ((height + kTile - 1) / kTile);
  partials_ = engine::TypedBuffer<float>(context, 2 * std::size_t{groups_});
}

void RenderLossKernels::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                               const RenderLossSettings& s, std::uint32_t surfel_count,
                               const engine::Buffer& positions, const engine::Buffer& colours,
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
  if (s.window_radius < 1 || s.window_radius > 31)
    throw std::invalid_argument("render loss: the SSIM window radius must be in 1..31");
  {  // the separable window's taps: the 1-D factor of the normalised 2-D Gaussian
    std::vector<float> taps;
    double sum = 0;
    for (int k = -s.window_radius; k <= s.window_radius; ++k)
      sum += std::exp(-k * k / (2.0 * s.window_sigma * s.window_sigma));
    for (int k = -s.window_radius; k <= s.window_radius; ++k)
      taps.push_back(
          static_cast<float>(std::exp(-k * k / (2.0 * s.window_sigma * s.window_sigma)) / sum));
    taps_.upload(taps);
  }
  const engine::Extent3 pixels{width_, height_, 1};
  SurfelBuffers bucketed;
  bucketed.count = surfel_count;
  bucketed.positions = &positions;
  buckets_kernel_.record(rec, camera, bucketed, depth_map_.buffer(), buckets_.buffer());
  rec.dispatch(bucket_surfels_kernel_, {positions, colours, buckets_.buffer(), bucket_surfels_}, p,
               pixels);
  rec.barrier();
  rec.dispatch(soft_, {bucket_surfels_, image, stats0_, stats1_, pixel_}, p, pixels);
  rec.barrier();
  auto window = [&](const engine::Image& a, const engine::Image& b, const engine::Image& out_a,
                    const engine::Image& out_b) {
    p.direction = 0;
    rec.dispatch(window_, {a, b, tmp0_, tmp1_, taps_.buffer()}, p, pixels);
    rec.barrier();
    p.direction = 1;
    rec.dispatch(window_, {tmp0_, tmp1_, out_a, out_b, taps_.buffer()}, p, pixels);
    rec.barrier();
  };
  window(stats0_, stats1_, mu0_, mu1_);
  rec.dispatch(ssim_, {mu0_, mu1_, coef0_, coef1_, ssim_image_.buffer(), partials_.buffer()}, p,
               pixels);
  rec.barrier();
  window(coef0_, coef1_, g0_, g1_);
  rec.dispatch(adjoint_kernel_, {pixel_, image, g0_, g1_, adjoint_}, p, pixels);
  rec.barrier();
  if (surfel_count > 0)
    rec.dispatch(grad_kernel_, {positions, colours, buckets_.buffer(), adjoint_, grad_.buffer()}, p,
                 {surfel_count, 1, 1});
  rec.barrier();
}

std::pair<double, std::size_t> RenderLossKernels::loss() const {
  const auto part = partials_.download();
  double sum = 0, count = 0;
  for (std::size_t g = 0; g < groups_; ++g) {  // in index order: deterministic
    sum += part[2 * g];
    count += part[2 * g + 1];
  }
  const auto scored = static_cast<std::size_t>(count + 0.5);
  return {scored ? sum / count : 0.0, scored};
}

RenderLossKernels::Result RenderLossKernels::download(std::uint32_t surfel_count) const {
  Result r;
  std::tie(r.loss, r.scored) = loss();
  const double count = static_cast<double>(r.scored);
  r.gradients = grad_.download();
  r.gradients.resize(surfel_count);
  const float scale = r.scored ? static_cast<float>(1.0 / count) : 0.0f;
  for (auto& g : r.gradients) g *= scale;
  r.ssim = ssim_image_.download();
  r.pixels = pixel_.download<glm::vec4>();
  return r;
}

RenderRowsKernel::RenderRowsKernel(engine::Context& context)
    : kernel_(context, detail::kernel_desc(KernelId::render_rows, {B, B, B, B, B, B, B},
                                           sizeof(gpu::RenderRowsParams), false)) {}

void RenderRowsKernel::record(engine::Recorder& rec, const CameraIntrinsics& camera,
                              const SurfelBuffers& surfels, const NodeTables& nodes,
                              std::uint32_t stride, float sqrt_alpha, float sqrt_kappa,
                              const engine::Buffer& gradients, const engine::Buffer& rows) const {
  gpu::RenderRowsParams p{};
  p.camera = detail::camera_params(camera);
  p.global = detail::rigid_params(nodes.global);
  const std::uint32_t surfel_count = surfels.count;
  p.surfel_count = surfel_count;
  p.stride = std::max(stride, 1u);
  p.row_count = row_count(surfel_count, p.stride);
  p.sqrt_alpha = sqrt_alpha;
  p.sqrt_kappa = sqrt_kappa;
  if (rows.size_bytes() < std::size_t{p.row_count} * kIcpRowFloats * sizeof(float))
    throw std::invalid_argument("render_rows: the row buffer is too small");
  if (p.row_count > 0)
    rec.dispatch(kernel_,
                 {detail::need(surfels.positions, "render_rows", "positions"),
                  detail::need(surfels.node_ids, "render_rows", "node ids"),
                  detail::need(surfels.weights, "render_rows", "skinning weights"),
                  detail::need(nodes.nodes, "render_rows", "nodes"),
                  detail::need(nodes.affines, "render_rows", "node affines"), gradients, rows},
                 p, {p.row_count, 1, 1});
  rec.barrier();
}

}  // namespace semsuper::tracker
