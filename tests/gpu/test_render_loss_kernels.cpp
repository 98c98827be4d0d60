// The render-loss kernels (render_soft, gaussian_window, ssim_terms, render_grad) against
// render_loss_reference, and the GPU gradient against central differences of the GPU loss.
#include <catch2/catch.hpp>

#include <glm/geometric.hpp>

#include <cmath>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/tracker/render_loss.h"

using namespace semsuper;
using namespace semsuper::tracker;

namespace {

CameraIntrinsics camera() {
  CameraIntrinsics c;
  c.width = 64;
  c.height = 48;
  c.fx = c.fy = 300.0f;
  c.cx = 31.5f;
  c.cy = 23.5f;
  return c;
}

// A textured plane at 0.3 m, one jittered surfel per pixel, with a band 4 mm in front of it over
// part of the image (two depth layers, so the depth window matters).
struct Scene {
  std::vector<glm::vec4> positions;
  std::vector<float> grey;
};
Scene scene(std::uint32_t seed, glm::vec2 shift = glm::vec2(0)) {
  const auto c = camera();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  Scene s;
  for (std::uint32_t y = 0; y < c.height; ++y)
    for (std::uint32_t x = 0; x < c.width; ++x) {
      const float px = static_cast<float>(x) + u(rng) + shift.x,
                  py = static_cast<float>(y) + u(rng) + shift.y;
      const bool band = px > 20 && px < 34;
      const float z = (band ? 0.296f : 0.3f) + 0.0004f * u(rng);
      const float t = 0.5f + 0.2f * std::sin(0.9f * px + 0.4f * py) +
                      0.2f * std::cos(0.3f * px - 1.0f * py) + (band ? 0.15f : 0.0f);
      s.positions.emplace_back((px - c.cx) * z / c.fx, (py - c.cy) * z / c.fy, z, 0.001f);
      s.grey.push_back(t);
    }
  return s;
}

struct Gpu {
  RenderLossKernels kernels;
  engine::TypedBuffer<glm::vec4> positions;
  engine::TypedBuffer<float> grey, image;
  Gpu(engine::Context& ctx, const Scene& s, const std::vector<float>& img)
      : kernels(ctx, camera().width, camera().height),
        positions(ctx, std::span<const glm::vec4>(s.positions)),
        grey(ctx, std::span<const float>(s.grey)),
        image(ctx, std::span<const float>(img)) {}
  RenderLossKernels::Result run(engine::Context& ctx, const std::vector<glm::vec4>& pos) {
    positions.upload(pos);
    engine::Recorder rec(ctx);
    rec.begin();
    kernels.record(rec, camera(), {}, static_cast<std::uint32_t>(pos.size()), positions.buffer(),
                   grey.buffer(), image.buffer());
    rec.submit_and_wait();
    return kernels.download(static_cast<std::uint32_t>(pos.size()));
  }
};

}  // namespace

TEST_CASE("render loss kernels match the reference: rendering, SSIM, loss, gradients",
          "[kernel][render-loss]") {
  auto& ctx = test::gpu();
  const auto c = camera();
  const auto truth = scene(3);
  const auto image =
      render_loss_reference(c, truth.positions, truth.grey,
                            std::vector<float>(std::size_t{c.width} * c.height, 0.0f))
          .rendered;
  const auto model = scene(3, {0.7f, -0.4f});
  const auto ref = render_loss_reference(c, model.positions, model.grey, image);
  Gpu g(ctx, model, image);
  const auto gpu = g.run(ctx, model.positions);
  REQUIRE_NO_VALIDATION_MESSAGES();
  INFO("loss " << gpu.loss << " vs " << ref.loss << ", scored " << gpu.scored << " vs "
               << ref.scored);
  REQUIRE(ref.scored > 1000);
  CHECK(std::abs(static_cast<double>(gpu.scored) - static_cast<double>(ref.scored)) <=
        static_cast<double>(ref.scored) / 200.0);
  CHECK(gpu.loss == Approx(ref.loss).epsilon(2e-3));
  float r_diff = 0, s_diff = 0;
  for (std::size_t i = 0; i < image.size(); ++i) {
    r_diff = std::max(r_diff, std::abs(gpu.pixels[i].x - ref.rendered[i]));
    if (gpu.ssim[i] != 0.0f && ref.ssim[i] != 0.0f)
      s_diff = std::max(s_diff, std::abs(gpu.ssim[i] - ref.ssim[i]));
  }
  CHECK(r_diff < 1e-5f);
  CHECK(s_diff < 1e-3f);
  double largest = 0, worst = 0;
  std::size_t nonzero = 0;
  for (std::size_t s = 0; s < model.positions.size(); ++s) {
    largest = std::max(largest, glm::length(ref.grad_x[s]));
    worst = std::max(worst, glm::length(glm::dvec3(glm::vec3(gpu.gradients[s])) - ref.grad_x[s]));
    nonzero += glm::length(ref.grad_x[s]) > 0;
  }
  INFO("gradients: worst difference " << worst << " of largest " << largest);
  CHECK(nonzero > model.positions.size() / 2);
  CHECK(worst < 1e-4 * largest);  // measured 2e-6
}

TEST_CASE("render loss kernels: the GPU gradient equals central differences of the GPU loss",
          "[kernel][render-loss]") {
  auto& ctx = test::gpu();
  const auto c = camera();
  const auto truth = scene(5);
  const auto image =
      render_loss_reference(c, truth.positions, truth.grey,
                            std::vector<float>(std::size_t{c.width} * c.height, 0.0f))
          .rendered;
  const auto model = scene(5, {0.5f, 0.3f});
  Gpu g(ctx, model, image);
  const auto base = g.run(ctx, model.positions);
  double largest = 0;
  for (const auto& v : base.gradients)
    largest = std::max(largest, double(glm::length(glm::vec3(v))));
  std::mt19937 rng(2);
  std::size_t checked = 0;
  double worst = 0;
  for (int trial = 0; trial < 3000 && checked < 12; ++trial) {
    const auto s = static_cast<std::size_t>(rng() % model.positions.size());
    const glm::vec3 p(model.positions[s]);
    const float u = c.fx * p.x / p.z + c.cx, v = c.fy * p.y / p.z + c.cy;
    if (std::abs(u - std::round(u)) > 0.4f || std::abs(v - std::round(v)) > 0.4f) continue;
    if (glm::length(glm::vec3(base.gradients[s])) < 0.05 * largest) continue;
    const float h = 1e-5f;  // 0.01 px: float losses need a larger step than the CPU check
    for (int axis = 0; axis < 2; ++axis) {
      auto plus = model.positions, minus = model.positions;
      plus[s][axis] += h;
      minus[s][axis] -= h;
      const double lp = g.run(ctx, plus).loss, lm = g.run(ctx, minus).loss;
      const double fd = (lp - lm) / (double(plus[s][axis]) - double(minus[s][axis]));
      worst = std::max(worst, std::abs(fd - base.gradients[s][axis]));
    }
    ++checked;
  }
  INFO("worst |fd - analytic| " << worst << " of gradients up to " << largest);
  CHECK(checked >= 6);
  CHECK(worst < 3e-3 * largest);  // measured 2e-4
  REQUIRE_NO_VALIDATION_MESSAGES();
}
