// point_splat: the flow term's reference image at the resolution DIS matches at, from the
// surfels' centres: per pixel the front surfel (nearest centre) and the mean grey of the
// surfels in its layer (a box filter of the model, as DIS's pyramid filters a full-size image).
#pragma once
#include <glm/vec4.hpp>

#include <cstdint>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/context.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

struct PointSplatSettings {
  /// In the front layer of a pixel: depth <= front depth * (1 + this) (the flow's own visibility
  /// test, flow.max_depth_gap_rel, is 2 %).
  float layer_depth_rel = 0.02f;
  float near_m = 0.002f;  ///< nearer surfels are not drawn (SplatSettings::near_m)
};

/// Per pixel of `camera` (the model frame is its frame): (mean grey of the front layer, front
/// depth (m), label of the front surfel (argmax of its scores; 255 without scores), 1), or all
/// zero where no surfel centre falls. Grey is (r + g + b) / 3 clamped to [0, 1], summed in fixed
/// point (round(grey * 65535)) as the kernel does.
std::vector<glm::vec4> point_splat_reference(const CameraIntrinsics& camera,
                                             const PointSplatSettings& settings,
                                             const SurfelArrays& surfels);

class PointSplatKernel {
 public:
  PointSplatKernel(engine::Context& context, std::uint32_t width, std::uint32_t height);
  /// Records the clears and the three passes for surfel buffers on the device (scores: null
  /// when class_groups is 0).
  void record(engine::Recorder& rec, const CameraIntrinsics& camera,
              const PointSplatSettings& settings, std::uint32_t surfel_count,
              const engine::Buffer& positions, const engine::Buffer& colours,
              const engine::Buffer* scores, std::uint32_t class_groups);
  /// The image of the last recorded (and submitted) pass: width * height texels.
  std::vector<glm::vec4> download() const { return out_.download(); }

 private:
  engine::Kernel kernel_;
  std::uint32_t width_, height_;
  engine::TypedBuffer<std::uint32_t> front_, index_, sum_, count_;
  engine::TypedBuffer<glm::vec4> out_;
};

}  // namespace semsuper::tracker
