// The render loss (paper eq. 5, issue 7): L = (1/N) sum_p ((1 - SSIM(I, R(S))(p)) / 2)^2 between
// the input image I and a differentiable splat rendering R of the warped surfels, over the N
// pixels whose whole SSIM window is rendered. This header is the readable spec: the CPU
// reference of the forward pass and of its analytic gradient, which the compute kernels will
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

#include "semsuper/tracker/camera.h"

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

}  // namespace semsuper::tracker
