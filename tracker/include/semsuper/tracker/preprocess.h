// Per-frame preprocessing (REFERENCE.md section 2, paper sec. III-B): depth -> points -> normals.
// Each kernel has a CPU reference with the same parameters; the references are the spec.
#pragma once
#include <glm/vec4.hpp>

#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/image.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"

namespace semsuper::tracker {

/// CPU reference of depth_to_points.comp. `depth_m` is row-major width x height, metres.
/// Returns camera-frame points (metres), w = 1 where valid, (0, 0, 0, 0) where the depth is
/// non-finite, <= 0 or outside `range`.
std::vector<glm::vec4> depth_to_points_reference(const CameraIntrinsics& camera,
                                                 std::span<const float> depth_m,
                                                 const DepthRange& range);

/// CPU reference of estimate_normals.comp: for a valid pixel whose 8 neighbours are all valid,
/// n = normalise(sum_k d_k x d_{k+1}) over the neighbour vectors d_k in counter-clockwise order,
/// flipped to face the camera (n . p <= 0). Else (0, 0, 0, 0); the one-pixel border is invalid.
/// With max_depth_jump_m > 0 a pixel is also invalid where a neighbour's z differs by more.
std::vector<glm::vec4> estimate_normals_reference(std::span<const glm::vec4> points,
                                                  std::uint32_t width, std::uint32_t height,
                                                  float max_depth_jump_m = 0.0f,
                                                  std::uint32_t radius_px = 1);

/// Bilateral smoothing parameters (0 radius: off).
struct BilateralSettings {
  int radius_px = 2;
  float sigma_space_px = 1.5f;
  float sigma_range_m = 0.0015f;
};

/// CPU reference of bilateral_depth.comp: each valid pixel becomes the weighted mean of the valid
/// pixels within the radius, weights exp(-d^2 / 2 s^2) exp(-(z - z0)^2 / 2 r^2); missing depth
/// (<= 0 or non-finite) is 0 in the output.
std::vector<float> bilateral_depth_reference(std::span<const float> depth_m, std::uint32_t width,
                                             std::uint32_t height, const BilateralSettings& s);

/// bilateral_depth.comp: depth buffer -> filtered depth buffer.
class BilateralDepthKernel {
 public:
  explicit BilateralDepthKernel(engine::Context& context);
  void record(engine::Recorder& recorder, std::uint32_t width, std::uint32_t height,
              const BilateralSettings& settings, const engine::Buffer& depth_m,
              const engine::Buffer& filtered_m) const;

 private:
  engine::Kernel kernel_;
};

/// depth_to_points.comp: depth buffer (float, metres) -> rgba32f point image.
class DepthToPointsKernel {
 public:
  explicit DepthToPointsKernel(engine::Context& context);
  /// Records the dispatch and the barrier that makes `points` readable.
  void record(engine::Recorder& recorder, const CameraIntrinsics& camera, const DepthRange& range,
              const engine::Buffer& depth_m, const engine::Image& points) const;

 private:
  engine::Kernel kernel_;
};

/// estimate_normals.comp: rgba32f point image -> rgba32f normal image.
class EstimateNormalsKernel {
 public:
  explicit EstimateNormalsKernel(engine::Context& context);
  void record(engine::Recorder& recorder, const engine::Image& points, const engine::Image& normals,
              float max_depth_jump_m = 0.0f, std::uint32_t radius_px = 1) const;

 private:
  engine::Kernel kernel_;
};

}  // namespace semsuper::tracker
