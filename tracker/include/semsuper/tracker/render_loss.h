// The render loss (paper eq. 5): L = (1/N) sum_p ((1 - SSIM(I, R(S))(p)) / 2)^2 between
// the input image I and a differentiable splat rendering R of the warped surfels, over the N
// pixels whose whole SSIM window is rendered. This header is the readable spec: the CPU
// reference of the forward pass and of its analytic gradient, which the compute kernels
// mirror. Grey images (mean of R, G, B) in [0, 1].
//
// Differentiable splatting (in the spirit of Pulsar, without its learned parameters):
//  * buckets: every pixel holds the surfel whose projection rounds to it, nearest depth first,
//    then lowest index (the fusion index map's rule, so it is deterministic);
//  * a pixel p blends the bucket surfels of its 5x5 neighbourhood whose depth is within
//    depth_window_m of the nearest of them, with weights w_i = exp(-|p - u_i|^2 / (2 sigma^2))
//    that are smooth in the projected centre u_i: R(p) = sum w_i g_i / sum w_i (g_i the
//    surfel's grey value);
//  * the gradient keeps the bucket assignment and the depth selection fixed (they change only
//    where a centre crosses a pixel edge or a surfel crosses the depth window).
// SSIM: Gaussian window 11x11, sigma 1.5 (Python-SuPer / pytorch-ssim), C1 = 0.01^2,
// C2 = 0.03^2; a pixel is scored when its window lies inside the image and the window's
// Gaussian-weighted rendered fraction is at least 1 - 1e-4 (every pixel but possibly a corner).
#pragma once
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/context.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/fusion_index_map.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

struct RenderLossSettings {
  float sigma_px = 0.7f;          ///< footprint of a surfel's contribution
  float depth_window_m = 0.003f;  ///< blend only surfels this close to the nearest at a pixel
  int window_radius = 5;          ///< SSIM window 11 x 11
  float window_sigma = 1.5f;
  float c1 = 1e-4f, c2 = 9e-4f;
};

struct RenderLossResult {
  double loss = 0;
  std::size_t scored = 0;           ///< N, pixels in the loss
  std::vector<float> rendered;      ///< R per pixel (0 where nothing is rendered)
  std::vector<float> weight;        ///< sum of w per pixel (0: not rendered)
  std::vector<float> ssim;          ///< SSIM per scored pixel, 0 elsewhere
  std::vector<glm::dvec2> grad_uv;  ///< dL/du per surfel (pixels)
  std::vector<glm::dvec3> grad_x;   ///< dL/dx per surfel (camera-frame position, metres)
};

/// `positions`: warped surfels in the camera frame (xyz; w unused); `grey`: one value per surfel;
/// `image`: the input's grey values, width x height.
RenderLossResult render_loss_reference(const CameraIntrinsics& camera,
                                       std::span<const glm::vec4> positions,
                                       std::span<const float> grey, std::span<const float> image,
                                       const RenderLossSettings& settings = {});

/// The normalised Gaussian window weights, (2 r + 1)^2 row-major.
std::vector<double> ssim_window(int radius, float sigma);

/// The render loss in the solver (render_rows.comp): one row per strided sample surfel s =
/// k * stride with a gradient g (unscaled dL/dx of the warped point): residual |G| / (2 sqrt(l)),
/// derivative sqrt(l) G / |G| with respect to the warped point, G = alpha g, alpha = weight *
/// stride / N, l = alpha kappa (fx / z)^2. Then J^T r = G / 2 and J^T J = l along G: the
/// Gauss-Newton model of weight * L with curvature kappa per squared pixel along the gradient.
/// Rows in icp_terms' 48-float layout; invalid (zero) where the sample has no gradient.
std::vector<float> render_rows_reference(const CameraIntrinsics& camera, const Rigid& global,
                                         std::span<const GpuNode> nodes,
                                         const SurfelArrays& surfels,
                                         std::span<const glm::vec4> gradients, std::uint32_t stride,
                                         float sqrt_alpha, float sqrt_kappa);

/// Multiplies rows (render_rows' layout) by `factor`: residual and derivatives, not the valid flag
/// or the node ids. render_rows(alpha) == scale_rows(render_rows(1), sqrt(alpha)).
void scale_rows(std::vector<float>& rows, float factor);

class RenderRowsKernel {
 public:
  explicit RenderRowsKernel(engine::Context& context);
  static std::uint32_t row_count(std::uint32_t surfel_count, std::uint32_t stride) {
    return (surfel_count + stride - 1) / stride;
  }
  /// Reads the surfels' (unwarped) positions and skinning and the per-surfel gradients.
  void record(engine::Recorder& rec, const CameraIntrinsics& camera, const SurfelBuffers& surfels,
              const NodeTables& nodes, std::uint32_t stride, float sqrt_alpha, float sqrt_kappa,
              const engine::Buffer& gradients, const engine::Buffer& rows) const;

 private:
  engine::Kernel kernel_;
};

/// The render loss on the device, mirroring render_loss_reference: fusion_index_map (buckets),
/// render_buckets, render_soft, gaussian_window (2 passes), ssim_terms, gaussian_window again on
/// the adjoint, render_adjoint, render_grad: 11 dispatches in one recording.
class RenderLossKernels {
 public:
  RenderLossKernels(engine::Context& context, std::uint32_t width, std::uint32_t height);

  /// `positions`: warped surfels (camera frame); `colours`: vec4 per surfel, grey = mean of
  /// rgb; `image`: the input's grey values per pixel (float).
  void record(engine::Recorder& rec, const CameraIntrinsics& camera,
              const RenderLossSettings& settings, std::uint32_t surfel_count,
              const engine::Buffer& positions, const engine::Buffer& colours,
              const engine::Buffer& image);

  struct Result {
    double loss = 0;
    std::size_t scored = 0;
    std::vector<glm::vec4> gradients;  ///< dL/dx (xyz) and |dL/du| (w) per surfel, scaled by 1/N
    std::vector<float> ssim;           ///< per pixel, 0 where not scored
    std::vector<glm::vec4> pixels;     ///< per pixel: R, sum of w, nearest depth, rendered
  };
  /// After the recording was submitted.
  Result download(std::uint32_t surfel_count) const;
  /// Only the loss and the scored count (what the solver needs between its two submissions).
  std::pair<double, std::size_t> loss() const;
  /// dL/dx per surfel, unscaled (multiply by 1 / scored), for kernels that chain it further.
  const engine::Buffer& gradients() const { return grad_.buffer(); }

 private:
  engine::Context* context_;
  std::uint32_t width_, height_;
  FusionIndexMapKernel buckets_kernel_;
  engine::Kernel bucket_surfels_kernel_, soft_, window_, ssim_, adjoint_kernel_, grad_kernel_;
  engine::TypedBuffer<std::uint32_t> depth_map_, buckets_;
  // Per-pixel intermediates are storage images: lavapipe serves 2-D neighbourhood reads from
  // images much faster than from buffers (LAVAPIPE.md; docs/performance.md "Render loss").
  engine::Image bucket_surfels_, stats0_, stats1_, pixel_, tmp0_, tmp1_, mu0_, mu1_, coef0_, coef1_,
      g0_, g1_, adjoint_;
  engine::TypedBuffer<float> ssim_image_, partials_, taps_;
  engine::TypedBuffer<glm::vec4> grad_;
  std::uint32_t groups_ = 0;
};

}  // namespace semsuper::tracker
