#include <semsuper/kernel_params.h>
#include <algorithm>

#include <stdexcept>

#include "kernel_setup.h"
#include "semsuper/shaders/kernel_id.h"
#include "semsuper/tracker/preprocess.h"

namespace semsuper::tracker {

namespace {
using detail::B;
using detail::I;
using shaders::KernelId;

using detail::camera_params;

void require(const std::string& problem, const char* what) {
  if (!problem.empty()) throw std::invalid_argument(std::string(what) + ": " + problem);
}
}  // namespace

static_assert(sizeof(gpu::DepthToPointsParams) <= 128);
static_assert(sizeof(gpu::DepthToPointsParams) == 48);
static_assert(sizeof(gpu::EstimateNormalsParams) == 16);

DepthToPointsKernel::DepthToPointsKernel(engine::Context& context)
    : kernel_(context, detail::kernel_desc(KernelId::depth_to_points, {B, I},
                                           sizeof(gpu::DepthToPointsParams), true)) {}

void DepthToPointsKernel::record(engine::Recorder& recorder, const CameraIntrinsics& camera,
                                 const DepthRange& range, const engine::Buffer& depth_m,
                                 const engine::Image& points) const {
  require(camera.validate(), "depth_to_points");
  require(range.validate(), "depth_to_points");
  const std::size_t pixels = std::size_t{camera.width} * camera.height;
  if (depth_m.size_bytes() < pixels * sizeof(float) || points.width() != camera.width ||
      points.height() != camera.height || points.format() != engine::ImageFormat::rgba32f)
    throw std::invalid_argument("depth_to_points: buffers do not match the camera's " +
                                std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                                " image");
  gpu::DepthToPointsParams p{};
  p.camera = camera_params(camera);
  p.min_depth_m = range.min_depth_m;
  p.max_depth_m = range.max_depth_m;
  recorder.dispatch(kernel_, {depth_m, points}, p, {camera.width, camera.height, 1});
  recorder.barrier();
}

static_assert(sizeof(gpu::BilateralParams) == 32);

BilateralDepthKernel::BilateralDepthKernel(engine::Context& context)
    : kernel_(context, detail::kernel_desc(KernelId::bilateral_depth, {B, B},
                                           sizeof(gpu::BilateralParams), true)) {}

void BilateralDepthKernel::record(engine::Recorder& recorder, std::uint32_t width,
                                  std::uint32_t height, const BilateralSettings& s,
                                  const engine::Buffer& depth_m,
                                  const engine::Buffer& filtered_m) const {
  const std::size_t bytes = std::size_t{width} * height * sizeof(float);
  if (depth_m.size_bytes() < bytes || filtered_m.size_bytes() < bytes)
    throw std::invalid_argument("bilateral_depth: buffers smaller than the image");
  if (s.radius_px < 0 || s.radius_px > 8 || !(s.sigma_space_px > 0) || !(s.sigma_range_m > 0))
    throw std::invalid_argument("bilateral_depth: radius must be 0..8 and the sigmas positive");
  gpu::BilateralParams p{};
  p.width = width;
  p.height = height;
  p.radius_px = s.radius_px;
  p.inv_two_sigma_space_sq = 1.0f / (2.0f * s.sigma_space_px * s.sigma_space_px);
  p.inv_two_sigma_range_sq = 1.0f / (2.0f * s.sigma_range_m * s.sigma_range_m);
  recorder.dispatch(kernel_, {depth_m, filtered_m}, p, {width, height, 1});
  recorder.barrier();
}

EstimateNormalsKernel::EstimateNormalsKernel(engine::Context& context)
    : kernel_(context, detail::kernel_desc(KernelId::estimate_normals, {I, I},
                                           sizeof(gpu::EstimateNormalsParams), true)) {}

void EstimateNormalsKernel::record(engine::Recorder& recorder, const engine::Image& points,
                                   const engine::Image& normals, float max_depth_jump_m,
                                   std::uint32_t radius_px) const {
  if (points.width() != normals.width() || points.height() != normals.height() ||
      points.format() != engine::ImageFormat::rgba32f ||
      normals.format() != engine::ImageFormat::rgba32f)
    throw std::invalid_argument(
        "estimate_normals: points and normals must be rgba32f images of "
        "the same size");
  gpu::EstimateNormalsParams p{};
  p.width = points.width();
  p.height = points.height();
  p.max_depth_jump_m = max_depth_jump_m;
  p.radius_px = std::max(radius_px, 1u);
  recorder.dispatch(kernel_, {points, normals}, p, {p.width, p.height, 1});
  recorder.barrier();
}

}  // namespace semsuper::tracker
