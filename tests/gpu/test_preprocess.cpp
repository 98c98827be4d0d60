// depth_to_points and estimate_normals against their CPU references.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/preprocess.h"
#include "test_data.h"

using namespace semsuper;

namespace {
struct Gpu {
  std::vector<glm::vec4> points, normals;
};

Gpu run_gpu(const tracker::CameraIntrinsics& cam, const std::vector<float>& depth,
            const tracker::DepthRange& range, float max_jump = 0.0f, std::uint32_t radius = 1) {
  auto& ctx = test::gpu();
  const tracker::DepthToPointsKernel to_points(ctx);
  const tracker::EstimateNormalsKernel to_normals(ctx);
  engine::TypedBuffer<float> d(ctx, std::span<const float>(depth));
  engine::Image points(ctx, cam.width, cam.height, engine::ImageFormat::rgba32f);
  engine::Image normals(ctx, cam.width, cam.height, engine::ImageFormat::rgba32f);
  engine::Recorder rec(ctx);
  rec.begin();
  to_points.record(rec, cam, range, d.buffer(), points);
  to_normals.record(rec, points, normals, max_jump, radius);
  rec.submit_and_wait();
  return {points.download<glm::vec4>(), normals.download<glm::vec4>()};
}

// Largest |a - b| over entries valid in both; counts entries whose validity differs.
struct Comparison {
  float max_abs = 0.0f;
  std::size_t validity_mismatches = 0;
  std::size_t valid = 0;
};
Comparison compare(const std::vector<glm::vec4>& a, const std::vector<glm::vec4>& b,
                   bool relative) {
  Comparison c;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if ((a[i].w > 0.5f) != (b[i].w > 0.5f)) {
      ++c.validity_mismatches;
      continue;
    }
    if (!(a[i].w > 0.5f)) {
      if (a[i] != glm::vec4(0) || b[i] != glm::vec4(0)) ++c.validity_mismatches;
      continue;
    }
    ++c.valid;
    float d = glm::length(glm::vec3(a[i]) - glm::vec3(b[i]));
    if (relative) d /= std::max(1e-6f, glm::length(glm::vec3(b[i])));
    c.max_abs = std::max(c.max_abs, d);
  }
  return c;
}
}  // namespace

TEST_CASE("depth_to_points matches its CPU reference, including invalid depths", "[kernel]") {
  tracker::DepthRange range;
  range.min_depth_m = 0.01f;
  range.max_depth_m = 1.0f;
  for (auto [w, h] : {std::pair{1u, 1u}, {13u, 1u}, {1u, 13u}, {13u, 13u}, {641u, 479u}}) {
    CAPTURE(w, h);
    const auto cam = test::test_camera(w, h);
    const auto depth = test::random_depth_with_invalid(std::size_t{w} * h, w * 31 + h);
    const auto gpu = run_gpu(cam, depth, range);
    const auto ref = tracker::depth_to_points_reference(cam, depth, range);
    const auto c = compare(gpu.points, ref, true);
    CHECK(c.validity_mismatches == 0);
    CHECK(c.max_abs <= 1e-6f);
    if (w * h > 100) CHECK(c.valid > w * h / 2);  // the test data is mostly valid
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("estimate_normals matches its CPU reference on smooth surfaces with holes", "[kernel]") {
  const tracker::DepthRange range;
  for (auto [w, h] : {std::pair{1u, 1u}, {3u, 3u}, {13u, 13u}, {641u, 479u}}) {
    CAPTURE(w, h);
    const auto cam = test::test_camera(w, h);
    const auto depth = test::smooth_depth(w, h, w + 1000 * h);
    const auto gpu = run_gpu(cam, depth, range);
    const auto ref_points = tracker::depth_to_points_reference(cam, depth, range);
    const auto ref = tracker::estimate_normals_reference(ref_points, w, h);
    const auto c = compare(gpu.normals, ref, false);
    CHECK(c.validity_mismatches == 0);
    CHECK(c.max_abs <= 1e-4f);
    if (w >= 13) CHECK(c.valid > (w - 2) * (h - 2) / 2);
    for (std::size_t i = 0; i < gpu.normals.size(); ++i)
      if (gpu.normals[i].w > 0.5f) {
        REQUIRE(std::abs(glm::length(glm::vec3(gpu.normals[i])) - 1.0f) < 1e-5f);
        REQUIRE(glm::dot(glm::vec3(gpu.normals[i]), glm::vec3(gpu.points[i])) <= 0.0f);
      }
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("estimate_normals on random (rough) depth still agrees with the reference", "[kernel]") {
  tracker::DepthRange range;
  range.min_depth_m = 0.01f;
  range.max_depth_m = 1.0f;
  const auto cam = test::test_camera(641, 479);
  auto depth = test::random_depth_with_invalid(641 * 479, 99);
  const auto gpu = run_gpu(cam, depth, range);
  const auto ref = tracker::estimate_normals_reference(
      tracker::depth_to_points_reference(cam, depth, range), 641, 479);
  const auto c = compare(gpu.normals, ref, false);
  // Rough surfaces make near-cancelling sums: allow a handful of sign/validity flips in float.
  CHECK(c.validity_mismatches <= 2);
  CHECK(c.valid > 1000);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("estimate_normals with a depth-jump limit invalidates edges, as the reference does",
          "[kernel]") {
  const tracker::DepthRange range{0.01f, 1.0f};
  const auto cam = test::test_camera(641, 479);
  auto depth = test::smooth_depth(641, 479, 7);
  for (std::uint32_t v = 0; v < 479; ++v)  // a 2 cm step: a depth edge
    for (std::uint32_t u = 300; u < 641; ++u) depth[std::size_t{v} * 641 + u] += 0.02f;
  const auto gpu = run_gpu(cam, depth, range, 0.003f);
  const auto ref = tracker::estimate_normals_reference(
      tracker::depth_to_points_reference(cam, depth, range), 641, 479, 0.003f);
  const auto c = compare(gpu.normals, ref, false);
  CHECK(c.validity_mismatches == 0);
  CHECK(c.max_abs <= 1e-4f);
  for (std::uint32_t v = 1; v + 1 < 479; v += 37) {  // no normal on either side of the edge
    CHECK(ref[std::size_t{v} * 641 + 299].w == 0.0f);
    CHECK(ref[std::size_t{v} * 641 + 300].w == 0.0f);
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("bilateral_depth matches its reference, keeps holes and edges", "[kernel]") {
  auto& ctx = test::gpu();
  const tracker::BilateralDepthKernel kernel(ctx);
  for (auto [w, h] : {std::pair{1u, 1u}, {13u, 13u}, {641u, 479u}}) {
    CAPTURE(w, h);
    auto depth = test::smooth_depth(w, h, w * 7 + h);
    std::mt19937 rng(w);
    std::normal_distribution<float> noise(0.0f, 0.0005f);
    for (auto& z : depth)
      if (z > 0) z += noise(rng);
    for (std::size_t i = 0; i < depth.size(); i += 11)
      depth[i] = std::nanf("");  // non-finite holes
    const tracker::BilateralSettings s{2, 1.5f, 0.0015f};
    engine::TypedBuffer<float> in(ctx, std::span<const float>(depth)), out(ctx, depth.size());
    engine::Recorder rec(ctx);
    rec.begin();
    kernel.record(rec, w, h, s, in.buffer(), out.buffer());
    rec.submit_and_wait();
    const auto gpu = out.download();
    const auto ref = tracker::bilateral_depth_reference(depth, w, h, s);
    float worst = 0;
    for (std::size_t i = 0; i < ref.size(); ++i) {
      REQUIRE((gpu[i] == 0.0f) == (ref[i] == 0.0f));
      worst = std::max(worst, std::abs(gpu[i] - ref[i]));
    }
    CHECK(worst < 1e-6f);
    if (w > 100) {  // smoothing lowers the noise of a smooth surface
      double raw = 0, filtered = 0;
      const auto clean = test::smooth_depth(w, h, w * 7 + h);
      std::size_t n = 0;
      for (std::size_t i = 0; i < ref.size(); ++i)
        if (ref[i] > 0 && clean[i] > 0 && std::isfinite(depth[i])) {
          raw += std::abs(depth[i] - clean[i]);
          filtered += std::abs(ref[i] - clean[i]);
          ++n;
        }
      CHECK(filtered < 0.6 * raw);
    }
  }
  // A 2 cm step survives (range weight), so points do not bleed across edges.
  std::vector<float> step(64 * 8);
  for (std::size_t i = 0; i < step.size(); ++i) step[i] = (i % 64) < 32 ? 0.10f : 0.12f;
  const auto r = tracker::bilateral_depth_reference(step, 64, 8, {2, 1.5f, 0.0015f});
  CHECK(r[3 * 64 + 31] == Approx(0.10f).margin(1e-6));
  CHECK(r[3 * 64 + 32] == Approx(0.12f).margin(1e-6));
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("preprocessing rejects mismatched inputs with a clear error", "[kernel]") {
  auto& ctx = test::gpu();
  const tracker::DepthToPointsKernel to_points(ctx);
  const auto cam = test::test_camera(16, 8);
  engine::TypedBuffer<float> small(ctx, 10);
  engine::Image points(ctx, 16, 8, engine::ImageFormat::rgba32f);
  engine::Recorder rec(ctx);
  rec.begin();
  CHECK_THROWS_AS(to_points.record(rec, cam, {}, small.buffer(), points), std::invalid_argument);
  auto bad = cam;
  bad.fx = 0;
  engine::TypedBuffer<float> ok(ctx, 16 * 8);
  CHECK_THROWS_WITH(to_points.record(rec, bad, {}, ok.buffer(), points), Catch::Contains("focal"));
  rec.submit_and_wait();
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("estimate_normals with a wider ring matches the reference and averages depth noise down",
          "[kernel]") {
  const tracker::DepthRange range{0.01f, 1.0f};
  const auto cam = test::test_camera(320, 240);
  const auto clean = test::smooth_depth(320, 240, 11);
  auto noisy = clean;
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 0.0003f);  // the synthetic sensor's 0.3 mm
  for (auto& z : noisy) z += noise(rng);
  const auto truth = tracker::estimate_normals_reference(
      tracker::depth_to_points_reference(cam, clean, range), 320, 240, 0.0f, 3);
  double error_at[2] = {0, 0};
  for (const std::uint32_t radius : {1u, 3u}) {
    CAPTURE(radius);
    const auto gpu = run_gpu(cam, noisy, range, 0.0f, radius);
    const auto ref = tracker::estimate_normals_reference(
        tracker::depth_to_points_reference(cam, noisy, range), 320, 240, 0.0f, radius);
    const auto c = compare(gpu.normals, ref, false);
    CHECK(c.validity_mismatches == 0);
    CHECK(c.max_abs <= 1e-3f);
    // The ring's radius is the border the kernel leaves invalid.
    CHECK(ref[std::size_t{120} * 320 + radius - 1].w == 0.0f);
    CHECK(ref[std::size_t{120} * 320 + radius].w == 1.0f);
    double sum = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < ref.size(); ++i)
      if (ref[i].w > 0.5f && truth[i].w > 0.5f) {
        sum += std::acos(std::clamp(glm::dot(glm::vec3(ref[i]), glm::vec3(truth[i])), -1.0f, 1.0f));
        ++n;
      }
    REQUIRE(n > 40000);
    error_at[radius == 1 ? 0 : 1] = sum / static_cast<double>(n);
  }
  INFO("mean angular error: radius 1 " << error_at[0] << " rad, radius 3 " << error_at[1]);
  CHECK(error_at[1] < 0.5 * error_at[0]);
  REQUIRE_NO_VALIDATION_MESSAGES();
}
