// The render-loss kernels against render_loss_reference, and the GPU gradient against central
// differences of the GPU loss. Each kernel's output is checked through what it feeds:
//   render_buckets, render_soft   the rendering R (to 1e-5) and everything after it (checked by
//                                 breaking render_buckets' grey: R, SSIM, loss and gradients fail)
//   gaussian_window, ssim_terms   SSIM per pixel (1e-3) and the loss (0.2 %)
//   render_adjoint, render_grad   the gradients (2e-6 of the largest; breaking render_adjoint's
//                                 last term fails both gradient checks)
//   render_rows                   its rows against render_rows_reference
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

std::vector<glm::vec4> grey_colours(const std::vector<float>& grey) {
  std::vector<glm::vec4> c;
  for (float g : grey) c.emplace_back(g, g, g, 0.0f);
  return c;
}

struct Gpu {
  RenderLossKernels kernels;
  engine::TypedBuffer<glm::vec4> positions;
  engine::TypedBuffer<glm::vec4> colours;  // grey in rgb
  engine::TypedBuffer<float> image;
  Gpu(engine::Context& ctx, const Scene& s, const std::vector<float>& img)
      : kernels(ctx, camera().width, camera().height),
        positions(ctx, std::span<const glm::vec4>(s.positions)),
        colours(ctx, std::span<const glm::vec4>(grey_colours(s.grey))),
        image(ctx, std::span<const float>(img)) {}
  RenderLossKernels::Result run(engine::Context& ctx, const std::vector<glm::vec4>& pos) {
    positions.upload(pos);
    engine::Recorder rec(ctx);
    rec.begin();
    kernels.record(rec, camera(), {}, static_cast<std::uint32_t>(pos.size()), positions.buffer(),
                   colours.buffer(), image.buffer());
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

TEST_CASE("render_rows matches its reference", "[kernel][render-loss]") {
  auto& ctx = test::gpu();
  const auto c = camera();
  const auto sc = scene(9);
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  SurfelArrays s;
  for (const auto& p : sc.positions) {
    s.positions.push_back(p);
    s.normals.emplace_back(0.0f, 0.0f, -1.0f, 1.0f);
    s.colours.emplace_back(0.5f);
    s.node_ids.emplace_back(rng() % 6, rng() % 6, rng() % 6, rng() % 6);
    glm::vec4 w(0.1f + std::abs(u(rng)), 0.1f + std::abs(u(rng)), 0.1f + std::abs(u(rng)),
                0.1f + std::abs(u(rng)));
    s.weights.push_back(w / (w.x + w.y + w.z + w.w));
  }
  std::vector<GpuNode> nodes(6);
  for (auto& n : nodes) {
    n.g = glm::vec4(0.02f * u(rng), 0.02f * u(rng), 0.3f, 0.0f);
    n.q = glm::vec4(0.02f * u(rng), 0.02f * u(rng), 0.02f * u(rng), 1.0f);
    n.b = glm::vec4(0.001f * u(rng), 0.001f * u(rng), 0.001f * u(rng), 0.0f);
  }
  std::vector<glm::vec4> grad(s.size());
  for (std::size_t i = 0; i < grad.size(); ++i)
    grad[i] = i % 5 == 0 ? glm::vec4(0) : glm::vec4(u(rng), u(rng), 0.1f * u(rng), 0.0f);
  const Rigid global{glm::vec4(0.01f, -0.005f, 0.002f, 0.9999f), glm::vec3(0.001f, 0.0f, -0.002f)};
  engine::TypedBuffer<glm::vec4> pos(ctx, std::span<const glm::vec4>(s.positions)),
      wts(ctx, std::span<const glm::vec4>(s.weights)), g(ctx, std::span<const glm::vec4>(grad));
  engine::TypedBuffer<glm::uvec4> ids(ctx, std::span<const glm::uvec4>(s.node_ids));
  engine::TypedBuffer<GpuNode> nd(ctx, std::span<const GpuNode>(nodes));
  const auto aff = node_affines(nodes);
  engine::TypedBuffer<GpuNodeAffine> af(ctx, std::span<const GpuNodeAffine>(aff));
  const std::uint32_t stride = 3;
  const auto n = static_cast<std::uint32_t>(s.size());
  engine::TypedBuffer<float> rows(
      ctx, std::size_t{RenderRowsKernel::row_count(n, stride)} * kIcpRowFloats);
  const RenderRowsKernel k(ctx);
  engine::Recorder rec(ctx);
  rec.begin();
  SurfelBuffers surfels;
  surfels.count = n;
  surfels.positions = &pos.buffer();
  surfels.node_ids = &ids.buffer();
  surfels.weights = &wts.buffer();
  k.record(rec, c, surfels, {global, &nd.buffer(), &af.buffer()}, stride, 0.03f, 0.7f, g.buffer(),
           rows.buffer());
  rec.submit_and_wait();
  REQUIRE_NO_VALIDATION_MESSAGES();
  const auto gpu = rows.download();
  const auto ref = render_rows_reference(c, global, nodes, s, grad, stride, 0.03f, 0.7f);
  REQUIRE(gpu.size() == ref.size());
  std::size_t valid = 0;
  float worst = 0;
  for (std::size_t r = 0; r < ref.size() / kIcpRowFloats; ++r) {
    const float* a = &gpu[r * kIcpRowFloats];
    const float* b = &ref[r * kIcpRowFloats];
    REQUIRE(a[1] == b[1]);
    if (b[1] == 0.0f) continue;
    ++valid;
    for (std::uint32_t q = 0; q < kIcpRowFloats; ++q)
      if (q < 4 || q >= 8) worst = std::max(worst, std::abs(a[q] - b[q]) / (1.0f + std::abs(b[q])));
  }
  CHECK(valid > ref.size() / kIcpRowFloats / 2);
  CHECK(worst < 5e-5f);
  // What the tracker relies on: rows at alpha scale from rows at alpha = 1 by sqrt(alpha).
  auto unit = render_rows_reference(c, global, nodes, s, grad, stride, 1.0f, 0.7f);
  scale_rows(unit, 0.03f);
  float scale_diff = 0, largest = 0;
  for (std::size_t i = 0; i < unit.size(); ++i) {
    if (i % kIcpRowFloats >= 4 && i % kIcpRowFloats < 8) continue;  // node ids
    scale_diff = std::max(scale_diff, std::abs(unit[i] - ref[i]));
    largest = std::max(largest, std::abs(ref[i]));
  }
  CHECK(largest > 0.0f);
  CHECK(scale_diff < 1e-5f * largest);  // float rounding only
}
