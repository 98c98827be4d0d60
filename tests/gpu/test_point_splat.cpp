// point_splat (the flow term's reference image at DIS's resolution) against its CPU reference,
// and the box filter it stands for.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/point_splat.h"

using namespace semsuper;
using namespace semsuper::tracker;

namespace {

// A sheet of surfels about one a frame pixel of a 2w x 2h camera (seen at half size: ~4 a
// pixel), with a second layer 2 cm behind part of it (hidden: not averaged in), random colours
// and labels in `groups` class groups, and a few surfels out of view or invalid.
SurfelArrays sheet(std::uint32_t seed, const CameraIntrinsics& full, std::uint32_t groups) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  SurfelArrays s;
  s.class_groups = groups;
  auto add = [&](float px, float py, float z) {
    const float x = (px - full.cx) * z / full.fx, y = (py - full.cy) * z / full.fy;
    s.positions.emplace_back(x, y, z, rng() % 50 == 0 ? 0.0f : 0.0004f);  // radius 0: invalid
    s.normals.emplace_back(0.0f, 0.0f, -1.0f, 1.0f);
    s.colours.emplace_back(u01(rng), u01(rng), u01(rng), 0.0f);
    for (std::uint32_t g = 0; g < groups; ++g) {
      glm::vec4 v(u01(rng), u01(rng), u01(rng), u01(rng));
      v /= v.x + v.y + v.z + v.w + 1e-3f;
      s.scores.push_back(v);
    }
  };
  for (std::uint32_t y = 0; y < full.height; ++y)
    for (std::uint32_t x = 0; x < full.width; ++x) {
      if (rng() % 9 == 0) continue;  // holes
      const float px = static_cast<float>(x) + 0.8f * (u01(rng) - 0.5f),
                  py = static_cast<float>(y) + 0.8f * (u01(rng) - 0.5f);
      add(px, py, 0.10f + 0.01f * px / static_cast<float>(full.width) + 0.0004f * u01(rng));
      if (x < full.width / 3) add(px, py, 0.12f);  // behind
    }
  add(-40.0f, 10.0f, 0.1f);   // out of view
  add(10.0f, 10.0f, 0.001f);  // nearer than near_m
  s.resize(s.positions.size());
  return s;
}

}  // namespace

TEST_CASE("point_splat matches its reference and box-filters the front layer", "[kernel][flow]") {
  auto& ctx = test::gpu();
  for (const auto& [W, H, d, groups] :
       {std::tuple{82u, 62u, 2u, 1u}, std::tuple{96u, 80u, 4u, 2u}, std::tuple{30u, 20u, 2u, 0u}}) {
    CAPTURE(W, H, d, groups);
    CameraIntrinsics full;
    full.width = W;
    full.height = H;
    full.fx = full.fy = 90.0f;
    full.cx = 0.5f * static_cast<float>(W) - 0.3f;
    full.cy = 0.5f * static_cast<float>(H) + 0.2f;
    const SurfelArrays s = sheet(W + d, full, groups);
    // The flow term's reduced camera: pixel j stands for frame pixels d j .. d j + d - 1.
    CameraIntrinsics cam = full;
    cam.width = (W + d - 1) / d;
    cam.height = (H + d - 1) / d;
    cam.fx /= static_cast<float>(d);
    cam.fy /= static_cast<float>(d);
    cam.cx = (full.cx + 0.5f) / static_cast<float>(d) - 0.5f;
    cam.cy = (full.cy + 0.5f) / static_cast<float>(d) - 0.5f;
    engine::TypedBuffer<glm::vec4> pos(ctx, std::span<const glm::vec4>(s.positions)),
        col(ctx, std::span<const glm::vec4>(s.colours)),
        sc(ctx,
           groups ? std::span<const glm::vec4>(s.scores) : std::span<const glm::vec4>(s.colours));
    PointSplatKernel k(ctx, cam.width, cam.height);
    const PointSplatSettings st;
    engine::Recorder rec(ctx);
    rec.begin();
    k.record(rec, cam, st, static_cast<std::uint32_t>(s.size()), pos.buffer(), col.buffer(),
             groups ? &sc.buffer() : nullptr, groups);
    rec.submit_and_wait();
    const auto gpu = k.download();
    const auto ref = point_splat_reference(cam, st, s);
    REQUIRE(gpu.size() == ref.size());
    // A centre exactly on a pixel edge may round either way: a few pixels may differ.
    std::size_t covered = 0, differ = 0;
    for (std::size_t i = 0; i < gpu.size(); ++i) {
      covered += ref[i].w > 0.5f;
      if (gpu[i].w != ref[i].w || gpu[i].y != ref[i].y || gpu[i].z != ref[i].z ||
          std::abs(gpu[i].x - ref[i].x) > 1e-6f)
        ++differ;
    }
    CHECK(differ <= 2);
    CHECK(covered > gpu.size() * 9 / 10);
    // The grey is the box filter of the front layer: the mean of the front surfels whose centre
    // rounds into the pixel (the layer behind and invalid surfels left out), within the
    // fixed-point rounding.
    std::vector<double> sum(gpu.size(), 0.0), n(gpu.size(), 0.0);
    for (std::size_t j = 0; j < s.size(); ++j) {
      const glm::vec4& x = s.positions[j];
      if (!(x.w > 0.0f) || x.z > 0.115f || x.z < st.near_m) continue;
      const long u = std::lround(cam.fx * x.x / x.z + cam.cx),
                 v = std::lround(cam.fy * x.y / x.z + cam.cy);
      if (u < 0 || v < 0 || u >= static_cast<long>(cam.width) || v >= static_cast<long>(cam.height))
        continue;
      const std::size_t i = static_cast<std::size_t>(v) * cam.width + static_cast<std::size_t>(u);
      sum[i] += (s.colours[j].r + s.colours[j].g + s.colours[j].b) / 3.0;
      n[i] += 1.0;
    }
    std::size_t averaged = 0, off = 0;
    for (std::size_t i = 0; i < gpu.size(); ++i) {
      if (n[i] == 0 || gpu[i].w < 0.5f) continue;
      ++averaged;
      off += std::abs(gpu[i].x - sum[i] / n[i]) > 1e-4;
    }
    CHECK(averaged > gpu.size() * 8 / 10);
    CHECK(off <= 2 + averaged / 200);  // a centre on a pixel edge
    if (groups == 0)
      for (const auto& t : gpu)
        if (t.w > 0.5f) REQUIRE(t.z == 255.0f);
  }
  // Nothing to draw: all zero; a camera of another size is refused.
  CameraIntrinsics cam;
  cam.width = 8;
  cam.height = 6;
  cam.fx = cam.fy = 10.0f;
  cam.cx = cam.cy = 3.0f;
  engine::TypedBuffer<glm::vec4> one(ctx, 1);
  PointSplatKernel k(ctx, 8, 6);
  engine::Recorder rec(ctx);
  rec.begin();
  k.record(rec, cam, {}, 0, one.buffer(), one.buffer(), nullptr, 0);
  rec.submit_and_wait();
  for (const auto& t : k.download()) CHECK(t == glm::vec4(0.0f));
  cam.width = 9;
  CHECK_THROWS_AS(k.record(rec, cam, {}, 0, one.buffer(), one.buffer(), nullptr, 0),
                  std::invalid_argument);
  REQUIRE_NO_VALIDATION_MESSAGES();
}
