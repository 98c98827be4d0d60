// The render loss's CPU reference (render_loss.h): its analytic gradient against central finite
// differences, zero loss on its own rendering, and an image-plane offset pulled back by this
// term alone.
#include <catch2/catch.hpp>

#include <glm/geometric.hpp>

#include <cmath>
#include <random>

#include "semsuper/tracker/render_loss.h"

using namespace semsuper;
using namespace semsuper::tracker;

namespace {

CameraIntrinsics camera() {
  CameraIntrinsics c;
  c.width = 48;
  c.height = 40;
  c.fx = c.fy = 300.0f;
  c.cx = 23.5f;
  c.cy = 19.5f;
  return c;
}

// A textured plane at 0.3 m: one surfel per pixel, slightly jittered, with a smooth random
// texture (blobs of a few pixels, so SSIM has structure to match).
struct Plane {
  std::vector<glm::vec4> positions;
  std::vector<float> grey;
};
Plane plane(std::uint32_t seed, glm::vec2 shift_px = glm::vec2(0)) {
  const auto c = camera();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  Plane p;
  for (std::uint32_t y = 0; y < c.height; ++y)
    for (std::uint32_t x = 0; x < c.width; ++x) {
      const float px = static_cast<float>(x) + u(rng), py = static_cast<float>(y) + u(rng);
      const float z = 0.3f + 0.0005f * u(rng);
      // Texture is a function of the surface point, so it moves with the surfel.
      const float t = 0.5f + 0.2f * std::sin(0.9f * px + 0.4f * py) +
                      0.2f * std::cos(0.3f * px - 1.0f * py) + 0.08f * std::sin(1.3f * (px + py));
      const float sx = px + shift_px.x, sy = py + shift_px.y;
      p.positions.emplace_back((sx - c.cx) * z / c.fx, (sy - c.cy) * z / c.fy, z, 0.001f);
      p.grey.push_back(t);
    }
  return p;
}

std::vector<float> blank() {
  return std::vector<float>(std::size_t{camera().width} * camera().height, 0.0f);
}

}  // namespace

TEST_CASE("render loss: zero on its own rendering, positive when shifted", "[render-loss]") {
  const auto c = camera();
  const auto truth = plane(3);
  const auto own = render_loss_reference(c, truth.positions, truth.grey, blank());
  std::vector<float> image(own.rendered);
  const auto same = render_loss_reference(c, truth.positions, truth.grey, image);
  CHECK(same.scored > 500);
  CHECK(same.loss < 1e-12);
  double g = 0;
  for (const auto& v : same.grad_uv) g = std::max(g, glm::length(v));
  CHECK(g < 1e-9);
  const auto moved = plane(3, {1.5f, -0.8f});
  const auto off = render_loss_reference(c, moved.positions, moved.grey, image);
  CHECK(off.loss > 1e-3);
}

TEST_CASE("render loss: analytic gradient equals central differences", "[render-loss]") {
  const auto c = camera();
  const auto truth = plane(5);
  const auto image = render_loss_reference(c, truth.positions, truth.grey, blank()).rendered;
  auto model = plane(5, {0.6f, 0.35f});
  const auto base = render_loss_reference(c, model.positions, model.grey, image);
  REQUIRE(base.loss > 1e-4);
  std::mt19937 rng(11);
  const double h = 2e-7;  // metres: 2e-4 px here, far from any bucket edge
  std::size_t checked = 0;
  double worst = 0, largest = 0;
  for (int trial = 0; trial < 400 && checked < 40; ++trial) {
    const auto s = static_cast<std::size_t>(rng() % model.positions.size());
    const glm::vec3 p(model.positions[s]);
    const float u = c.fx * p.x / p.z + c.cx, v = c.fy * p.y / p.z + c.cy;
    // Away from rounding edges (the bucket assignment is held fixed by the gradient).
    if (std::abs(u - std::round(u)) > 0.45f || std::abs(v - std::round(v)) > 0.45f) continue;
    if (glm::length(base.grad_x[s]) < 1e-6) continue;
    for (int axis = 0; axis < 3; ++axis) {
      auto plus = model.positions, minus = model.positions;
      plus[s][axis] += static_cast<float>(h);
      minus[s][axis] -= static_cast<float>(h);
      const double lp = render_loss_reference(c, plus, model.grey, image).loss;
      const double lm = render_loss_reference(c, minus, model.grey, image).loss;
      // The float position moved by the float-rounded step.
      const double step = static_cast<double>(plus[s][axis]) - static_cast<double>(minus[s][axis]);
      const double fd = (lp - lm) / step;
      const double an = base.grad_x[s][axis];
      worst = std::max(worst, std::abs(fd - an));
      largest = std::max(largest, std::abs(an));
    }
    ++checked;
  }
  INFO("worst |fd - analytic| " << worst << " of gradients up to " << largest);
  CHECK(checked >= 20);
  CHECK(worst < 1e-3 * largest);
}

TEST_CASE("render loss alone pulls an image-plane offset back", "[render-loss]") {
  // Gradient descent on one shared image-plane translation of all surfels (as one ED node would
  // move them): measured 1.39 -> 0.24 px in 60 steps, loss 0.017 -> 7e-5. Convergence slows
  // near the optimum: ((1 - SSIM) / 2)^2 is quartic in a small offset.
  const auto c = camera();
  const auto truth = plane(7);
  const auto image = render_loss_reference(c, truth.positions, truth.grey, blank()).rendered;
  glm::dvec2 offset(1.2, -0.7);
  const double start = glm::length(offset);
  double loss0 = 0, loss = 0;
  for (int it = 0; it < 60; ++it) {
    const auto model = plane(7, glm::vec2(offset));
    const auto r = render_loss_reference(c, model.positions, model.grey, image);
    if (it == 0) loss0 = r.loss;
    loss = r.loss;
    glm::dvec2 g(0);
    for (const auto& v : r.grad_uv) g += v;
    offset -= 2.0 * g;  // one shared translation: the sum of the per-surfel gradients
  }
  INFO("offset " << start << " px -> " << glm::length(offset) << " px, loss " << loss0 << " -> "
                 << loss);
  CHECK(glm::length(offset) < 0.3 * start);
  CHECK(loss < 0.2 * loss0);
}
