// Splat rendering of the surfel map (what `semsuper render` and `track --render` draw): every
// surfel is an oriented disc with its radius, seen by any pinhole camera with a pose.
//   splat_depth  visibility: nearest disc per pixel, deterministic (depth, then lowest index)
//   splat_shade  per pixel: colour, semantic colour (class palette, headlight-shaded), normal
//                and depth in the rendering camera, label, confidence, radius
// Each kernel has its CPU reference here (splat_render_reference), the readable spec.
#pragma once
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/context.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

/// A rendering camera: intrinsics and the pose of the model frame in it (x_cam = R x + t). The
/// model frame is the surfels' frame (the tracking camera's), so identity = the tracking view.
struct RenderView {
  CameraIntrinsics camera;
  glm::mat3 rotation{1.0f};
  glm::vec3 translation{0.0f};

  /// A camera on a circle around `target` (model frame), looking at it: `yaw_deg` turns about
  /// the tracking camera's y axis, `pitch_deg` tilts; at yaw = pitch = 0 it is where the
  /// tracking camera is when `distance_m` is the target's depth.
  static RenderView orbit(const CameraIntrinsics& camera, const glm::vec3& target, float distance_m,
                          float yaw_deg, float pitch_deg);
};

struct SplatSettings {
  float max_splat_px = 16.0f;  ///< footprint half-width cap (larger discs are clipped)
  float near_m = 0.002f;       ///< nearer surfels or disc points are not drawn
  /// Only index, depth, colour and the label (attributes: label, 0, 0, 1): semantic and
  /// normal_depth come back empty. For the flow term's reference image (half the shading).
  bool colour_only = false;
};

/// Class colours (linear 0-1) for labels 0..7, then the colour of surfels without scores.
using Palette = std::array<glm::vec4, 9>;
/// The first classes from `rgb` (8-bit), the rest grey; "no label" mid grey.
Palette make_palette(std::span<const std::array<std::uint8_t, 3>> rgb);

struct SplatImages {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint32_t> index;     ///< visible surfel, kNoSurfel (surfel_kernels.h) where none
  std::vector<float> depth;             ///< z in the rendering camera (m), 0 where none
  std::vector<glm::vec4> colour;        ///< surfel rgb, a = 1 where a surfel is seen
  std::vector<glm::vec4> semantic;      ///< palette colour x (0.35 + 0.65 |n . ray|), a = 1
  std::vector<glm::vec4> normal_depth;  ///< unit normal facing the viewer (camera frame), z
  std::vector<glm::vec4> attributes;    ///< label (255: none), confidence, radius, 1
};

/// The reference for both kernels: the same float arithmetic in the same order.
SplatImages splat_render_reference(const RenderView& view, const SplatSettings& settings,
                                   const SurfelArrays& surfels, const Palette& palette);

class SplatRenderer {
 public:
  /// `one_pass`: visibility in one pass with 64-bit atomics (splat_depth64) where the device
  /// has them, else the two passes of splat_depth; the images are the same either way.
  SplatRenderer(engine::Context& context, std::uint32_t width, std::uint32_t height,
                bool one_pass = true);
  /// Whether this renderer runs the one-pass visibility.
  bool one_pass() const { return one_pass_; }

  /// Records both visibility passes and the shading for surfel buffers already on the device.
  /// `scores`: class_groups vec4s per surfel, or nullptr (class_groups 0).
  void record(engine::Recorder& rec, const RenderView& view, const SplatSettings& settings,
              std::uint32_t surfel_count, const engine::Buffer& positions,
              const engine::Buffer& normals, const engine::Buffer& colours,
              const engine::Buffer* scores, std::uint32_t class_groups, const Palette& palette);
  /// The images of the last recorded (and submitted) render.
  SplatImages download() const;

  /// Uploads `surfels`, renders, downloads.
  SplatImages render(const SurfelArrays& surfels, const RenderView& view, const Palette& palette,
                     const SplatSettings& settings = {});

 private:
  engine::Context* context_;
  std::uint32_t width_, height_;
  bool one_pass_;
  bool colour_only_ = false;  // of the last record()
  engine::Kernel depth_kernel_, shade_kernel_;
  engine::TypedBuffer<std::uint32_t> depth_map_, index_map_;
  engine::TypedBuffer<std::uint64_t> packed_;  ///< one_pass: (depth bits << 32 | index)
  engine::TypedBuffer<glm::vec4> palette_, colour_, semantic_, normal_depth_, attributes_;
  engine::TypedBuffer<glm::vec4> positions_, normals_, colours_, scores_;  ///< render() uploads
};

}  // namespace semsuper::tracker
