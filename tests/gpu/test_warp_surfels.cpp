// warp_surfels against its CPU reference (the *_many variant: test_icp_terms.cpp).
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <bit>
#include <cmath>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/warp_surfels.h"
#include "surfel_scene.h"

using namespace semsuper;
using namespace semsuper::tracker;
using namespace semsuper::test;

TEST_CASE("warp_surfels matches its reference", "[kernel][tracker]") {
  auto& ctx = test::gpu();
  Scene s = make_scene(160, 4);
  Device d(ctx, s);
  const WarpSurfelsKernel k(ctx);
  engine::Recorder rec(ctx);
  rec.begin();
  k.record(rec, d.view(), d.tables(kGlobal));
  rec.submit_and_wait();
  warp_surfels_reference(kGlobal, s.nodes, s.surfels);
  CHECK(max_diff(d.positions.download(), s.surfels.positions) < 2e-6f);
  CHECK(max_diff(d.normals.download(), s.surfels.normals) < 2e-5f);
  REQUIRE_NO_VALIDATION_MESSAGES();
}
