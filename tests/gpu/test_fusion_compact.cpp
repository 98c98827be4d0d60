// fusion_compact (surfels and pixels) against its reference: exact, since the compaction only
// moves values.
#include <catch2/catch.hpp>

#include <bit>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/fusion_compact.h"
#include "semsuper/tracker/fusion_merge.h"
#include "surfel_scene.h"

using namespace semsuper;
using namespace semsuper::tracker;

namespace {

// n surfels, each unseen for 0-60 frames at frame 100 with confidence 0-20; so about a quarter
// is stale and unstable (unseen > 30, confidence < 10).
SurfelArrays random_surfels(std::size_t n, std::uint32_t groups, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::uniform_int_distribution<int> unseen(0, 60), id(0, 999);
  SurfelArrays s;
  s.class_groups = groups;
  for (std::size_t i = 0; i < n; ++i) {
    s.positions.push_back({u(rng), u(rng), 1.0f + u(rng), 0.001f});
    s.normals.push_back({u(rng), u(rng), u(rng), 10.0f + 10.0f * u(rng)});
    s.colours.push_back({u(rng), u(rng), u(rng), static_cast<float>(100 - unseen(rng))});
    s.node_ids.push_back(glm::uvec4(id(rng), id(rng), id(rng), id(rng)));
    s.weights.push_back({u(rng), u(rng), u(rng), u(rng)});
    for (std::uint32_t g = 0; g < groups; ++g) s.scores.push_back({u(rng), u(rng), u(rng), u(rng)});
  }
  return s;
}

template <class T>
engine::TypedBuffer<T> buffer_of(engine::Context& c, const std::vector<T>& v) {
  engine::TypedBuffer<T> b(c, std::max<std::size_t>(1, v.size()));
  if (!v.empty()) b.upload(v);
  return b;
}

template <class T>
std::vector<T> first(const engine::TypedBuffer<T>& b, std::size_t n) {
  auto v = b.download();
  v.resize(n);
  return v;
}

}  // namespace

TEST_CASE("fusion_compact_surfels keeps and deletes like its reference", "[kernel][tracker]") {
  auto& ctx = test::gpu();
  const FusionCompactKernel kernel(ctx);
  const CompactSettings settings{100, 30.0f, 10.0f};
  // Sizes around the run length (64) and one of many runs; with and without scores.
  for (const std::size_t n :
       {std::size_t{1}, std::size_t{63}, std::size_t{64}, std::size_t{65}, std::size_t{20011}}) {
    for (const std::uint32_t groups : {0u, 2u}) {
      CAPTURE(n, groups);
      const SurfelArrays in = random_surfels(n, groups, static_cast<std::uint32_t>(n + groups));
      const CompactedSurfels ref = fusion_compact_surfels_reference(in, settings);
      if (n > 1000) {  // the rule is exercised both ways
        CHECK(ref.deleted.size() > n / 8);
        CHECK(ref.kept.size() > n / 2);
      }
      auto pos = buffer_of(ctx, in.positions), nrm = buffer_of(ctx, in.normals),
           col = buffer_of(ctx, in.colours), w = buffer_of(ctx, in.weights),
           sc = buffer_of(ctx, in.scores);
      auto ids = buffer_of(ctx, in.node_ids);
      engine::TypedBuffer<glm::vec4> opos(ctx, n), onrm(ctx, n), ocol(ctx, n), ow(ctx, n),
          osc(ctx, std::max<std::size_t>(1, n * groups));
      engine::TypedBuffer<glm::uvec4> oids(ctx, n);
      const std::uint32_t runs = FusionCompactKernel::run_count(static_cast<std::uint32_t>(n));
      engine::TypedBuffer<std::uint32_t> offsets(ctx, runs + 1), deleted(ctx, n);
      const SurfelBuffers view{static_cast<std::uint32_t>(n),
                               &pos.buffer(),
                               &nrm.buffer(),
                               &col.buffer(),
                               &ids.buffer(),
                               &w.buffer(),
                               groups,
                               &sc.buffer()};
      const SurfelBuffers out{
          0,      &opos.buffer(), &onrm.buffer(), &ocol.buffer(), &oids.buffer(), &ow.buffer(),
          groups, &osc.buffer()};
      engine::Recorder rec(ctx);
      rec.begin();
      kernel.record_surfel_count(rec, view, settings, offsets.buffer());
      rec.submit_and_wait();
      const std::size_t kept = offsets.download()[runs];
      REQUIRE(kept == ref.kept.size());
      rec.begin();  // the scatter in a submission of its own, as fusion records it
      kernel.record_surfel_scatter(rec, view, out, settings, offsets.buffer(), deleted.buffer());
      rec.submit_and_wait();
      CHECK(first(opos, kept) == ref.kept.positions);
      CHECK(first(onrm, kept) == ref.kept.normals);
      CHECK(first(ocol, kept) == ref.kept.colours);
      CHECK(first(oids, kept) == ref.kept.node_ids);
      CHECK(first(ow, kept) == ref.kept.weights);
      if (groups) CHECK(first(osc, kept * groups) == ref.kept.scores);
      CHECK(first(deleted, n - kept) == ref.deleted);
    }
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("fusion_compact_pixels lists the new-surfel candidates in pixel order",
          "[kernel][tracker]") {
  auto& ctx = test::gpu();
  const FusionCompactKernel kernel(ctx);
  CameraIntrinsics cam;
  cam.width = 173;  // pixels not a multiple of the run length
  cam.height = 61;
  const std::size_t n = std::size_t{cam.width} * cam.height;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::uniform_int_distribution<std::uint32_t> flag(0, 3);
  std::vector<std::uint32_t> flags(n);
  std::vector<glm::vec4> pts(n), nrm(n), att(n);
  for (std::size_t i = 0; i < n; ++i) {
    // Mostly merged, a tenth candidates, in runs as real frames give them.
    flags[i] = (i / 7) % 10 == 3 ? kNewCandidate : flag(rng) == 0 ? kInvalidPixel : kMerged;
    pts[i] = {u(rng), u(rng), u(rng), 1.0f};
    nrm[i] = {u(rng), u(rng), u(rng), 1.0f};
    att[i] = {u(rng), u(rng), 0.0f, 0.0f};
  }
  const CompactedPixels ref = fusion_compact_pixels_reference(flags, pts, nrm, att);
  REQUIRE(ref.candidates.size() > n / 20);
  auto fb = buffer_of(ctx, flags);
  auto pi = test::image_of(ctx, cam, pts), ni = test::image_of(ctx, cam, nrm),
       ai = test::image_of(ctx, cam, att);
  FrameMaps maps;
  maps.points = &pi;
  maps.normals = &ni;
  maps.attributes = &ai;
  const std::uint32_t runs = FusionCompactKernel::run_count(static_cast<std::uint32_t>(n));
  engine::TypedBuffer<std::uint32_t> offsets(ctx, 2 * (runs + 1));
  engine::TypedBuffer<glm::vec4> candidates(ctx, 4 * n);
  engine::Recorder rec(ctx);
  rec.begin();
  kernel.record_pixels(rec, cam.width, cam.height, fb.buffer(), maps, offsets.buffer(),
                       candidates.buffer());
  rec.submit_and_wait();
  const CompactedPixels got =
      FusionCompactKernel::read_pixels(static_cast<std::uint32_t>(n), offsets, candidates);
  CHECK(got.merged == ref.merged);
  REQUIRE(got.candidates.size() == ref.candidates.size());
  std::size_t mismatches = 0;
  for (std::size_t c = 0; c < got.candidates.size(); ++c) {
    const auto &a = got.candidates[c], &b = ref.candidates[c];
    mismatches += a.pixel != b.pixel || a.point != b.point || a.normal != b.normal ||
                  a.attributes != b.attributes;
  }
  CHECK(mismatches == 0);
  REQUIRE_NO_VALIDATION_MESSAGES();
}
