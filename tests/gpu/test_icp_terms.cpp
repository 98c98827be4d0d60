// icp_terms (and icp_terms_many for graphs over 1024 nodes, and its semantic weightings) against
// its CPU reference, on a real synthetic frame with a randomly perturbed deformation graph.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <bit>
#include <cmath>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/icp_terms.h"
#include "semsuper/tracker/partial_sums.h"
#include "semsuper/tracker/warp_surfels.h"
#include "surfel_scene.h"

using namespace semsuper;
using namespace semsuper::tracker;
using namespace semsuper::test;

TEST_CASE("icp_terms matches its reference: rows, cost and count", "[kernel][tracker]") {
  auto& ctx = test::gpu();
  const Scene s = make_scene(160, 3);
  REQUIRE(s.surfels.size() > 5000);
  Device d(ctx, s);
  auto pi = image_of(ctx, s.cam, s.points), ni = image_of(ctx, s.cam, s.normals);
  const IcpTermsKernel k(ctx);
  const IcpSettings st{0.01f, 0.7f, 1.3f};
  for (std::uint32_t stride : {1u, 7u}) {
    CAPTURE(stride);
    const auto rows_n =
        IcpTermsKernel::row_count(static_cast<std::uint32_t>(s.surfels.size()), stride);
    engine::TypedBuffer<float> rows(ctx, std::size_t{rows_n} * kIcpRowFloats),
        partials(ctx, 2 * k.group_count(rows_n));
    engine::Recorder rec(ctx);
    rec.begin();
    FrameMaps maps;
    maps.points = &pi;
    maps.normals = &ni;
    k.record(rec, s.cam, d.view(), d.tables(kGlobal), maps, stride, st, rows.buffer(),
             partials.buffer());
    rec.submit_and_wait();
    const auto gpu_rows = rows.download();
    const auto ref =
        icp_terms_reference(s.cam, kGlobal, s.nodes, s.surfels, s.points, s.normals, stride, st);
    std::size_t valid_mismatch = 0, valid = 0;
    float worst = 0;
    for (std::uint32_t r = 0; r < rows_n; ++r) {
      const float* a = &gpu_rows[std::size_t{r} * kIcpRowFloats];
      const float* b = &ref.rows[std::size_t{r} * kIcpRowFloats];
      if (a[1] != b[1]) {
        ++valid_mismatch;  // a correspondence exactly at a rejection threshold
        continue;
      }
      if (a[1] == 0.0f) continue;
      ++valid;
      for (int k4 = 4; k4 < 8; ++k4)
        REQUIRE(std::bit_cast<std::uint32_t>(a[k4]) == std::bit_cast<std::uint32_t>(b[k4]));
      for (std::uint32_t c = 0; c < kIcpRowFloats; ++c)
        if (c < 4 || c >= 8)
          worst = std::max(worst, std::abs(a[c] - b[c]) / (1.0f + std::abs(b[c])));
    }
    CHECK(valid > rows_n / 3);
    CHECK(valid_mismatch <= rows_n / 1000 + 1);
    CHECK(worst < 5e-5f);  // relative: float sums over 4 nodes in another order
    const auto part = partials.download();
    const auto sums = sum_rows(part, 2);  // cost, count per workgroup
    const double cost = sums[0], count = sums[1];
    CHECK(std::abs(count - ref.count) <= static_cast<double>(valid_mismatch));
    CHECK(cost == Approx(ref.cost).epsilon(1e-3));
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("warp_surfels_many and icp_terms_many (graphs over 1024 nodes) match the references",
          "[kernel][tracker]") {
  auto& ctx = test::gpu();
  Scene s = test::with_node_copies(make_scene(160, 4));
  REQUIRE(s.nodes.size() > 1024);
  Device d(ctx, s);
  auto pi = image_of(ctx, s.cam, s.points), ni = image_of(ctx, s.cam, s.normals);
  const IcpTermsKernel icp(ctx);
  const IcpSettings st{0.01f, 0.7f, 1.3f};
  const auto rows_n = IcpTermsKernel::row_count(static_cast<std::uint32_t>(s.surfels.size()), 1);
  engine::TypedBuffer<float> rows(ctx, std::size_t{rows_n} * kIcpRowFloats),
      partials(ctx, 2 * icp.group_count(rows_n));
  const WarpSurfelsKernel warp(ctx);
  engine::Recorder rec(ctx);
  rec.begin();
  FrameMaps maps;
  maps.points = &pi;
  maps.normals = &ni;
  icp.record(rec, s.cam, d.view(), d.tables(kGlobal), maps, 1, st, rows.buffer(),
             partials.buffer());
  warp.record(rec, d.view(), d.tables(kGlobal));
  rec.submit_and_wait();
  const auto ref =
      icp_terms_reference(s.cam, kGlobal, s.nodes, s.surfels, s.points, s.normals, 1, st);
  const auto gpu_rows = rows.download();
  std::size_t valid = 0, mismatch = 0;
  float worst = 0;
  for (std::uint32_t r = 0; r < rows_n; ++r) {
    const float* a = &gpu_rows[std::size_t{r} * kIcpRowFloats];
    const float* b = &ref.rows[std::size_t{r} * kIcpRowFloats];
    if (a[1] != b[1]) {
      ++mismatch;
      continue;
    }
    if (a[1] == 0.0f) continue;
    ++valid;
    for (int k4 = 4; k4 < 8; ++k4)  // the high node ids made it into the rows
      REQUIRE(std::bit_cast<std::uint32_t>(a[k4]) == std::bit_cast<std::uint32_t>(b[k4]));
    for (std::uint32_t c = 0; c < kIcpRowFloats; ++c)
      if (c < 4 || c >= 8) worst = std::max(worst, std::abs(a[c] - b[c]) / (1.0f + std::abs(b[c])));
  }
  CHECK(valid > rows_n / 3);
  CHECK(mismatch <= rows_n / 1000 + 1);
  CHECK(worst < 5e-5f);
  warp_surfels_reference(kGlobal, s.nodes, s.surfels);
  CHECK(max_diff(d.positions.download(), s.surfels.positions) < 2e-6f);
  CHECK(max_diff(d.normals.download(), s.surfels.normals) < 2e-5f);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("icp_terms with JSD and same-label weighting matches its reference",
          "[kernel][semantic]") {
  auto& ctx = test::gpu();
  const SemanticScene s = make_semantic_scene(11);
  SemanticDevice d(ctx, s);
  const IcpTermsKernel k(ctx);
  const auto rows_n = IcpTermsKernel::row_count(static_cast<std::uint32_t>(s.surfels.size()), 2);
  engine::TypedBuffer<float> rows(ctx, std::size_t{rows_n} * kIcpRowFloats),
      partials(ctx, 2 * k.group_count(rows_n));
  auto run = [&](const IcpSettings& st) {
    engine::Recorder rec(ctx);
    rec.begin();
    k.record(rec, s.cam, d.view(static_cast<std::uint32_t>(s.surfels.size())),
             d.tables(kSemanticGlobal), d.frame(), 2, st, rows.buffer(), partials.buffer());
    rec.submit_and_wait();
    return rows.download();
  };
  IcpSettings plain{0.01f, 0.7f, 1.0f};
  IcpSettings soft = plain, hard = plain;
  soft.semantic = SemanticIcp::jsd;
  soft.jsd_scale = 1.0f;
  hard.semantic = SemanticIcp::same_label;
  const auto ref_plain = icp_terms_reference(s.cam, kSemanticGlobal, s.nodes, s.surfels, s.points,
                                             s.normals, 2, plain, s.frame_scores);
  const auto ref_soft = icp_terms_reference(s.cam, kSemanticGlobal, s.nodes, s.surfels, s.points,
                                            s.normals, 2, soft, s.frame_scores);
  const auto ref_hard = icp_terms_reference(s.cam, kSemanticGlobal, s.nodes, s.surfels, s.points,
                                            s.normals, 2, hard, s.frame_scores);
  const std::size_t valid_soft = compare_rows(run(soft), ref_soft.rows, rows_n, 5e-5f);
  const std::size_t valid_hard = compare_rows(run(hard), ref_hard.rows, rows_n, 5e-5f);
  // The weighting does something: rho = (r_soft / r_plain)^2 lies in [1/2, 1] (ln 2 bound of
  // the JSD), and below 0.9 for a few pairs of disagreeing scores; hard drops pairs.
  std::size_t weak = 0;
  for (std::size_t r = 0; r < rows_n; ++r) {
    const float a = ref_soft.rows[r * kIcpRowFloats], b = ref_plain.rows[r * kIcpRowFloats];
    if (ref_soft.rows[r * kIcpRowFloats + 1] == 0.0f || std::abs(b) < 1e-7f) continue;
    const float rho = (a / b) * (a / b);
    REQUIRE(rho >= 0.5f - 1e-3f);
    REQUIRE(rho <= 1.0f + 1e-3f);
    weak += rho < 0.9f;
  }
  CHECK(valid_soft == ref_plain.count);
  CHECK(weak > 20);
  CHECK(valid_hard < ref_plain.count);
  CHECK(valid_hard > ref_plain.count / 2);
  REQUIRE_NO_VALIDATION_MESSAGES();
}
