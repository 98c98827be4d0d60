// frame_attributes against its CPU reference, on odd sizes.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include <bit>
#include <cmath>
#include <random>

#include "gpu_test_support.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/frame_attributes.h"
#include "surfel_scene.h"

using namespace semsuper;
using namespace semsuper::tracker;
using namespace semsuper::test;

TEST_CASE("frame_attributes matches its reference", "[kernel][tracker]") {
  auto& ctx = test::gpu();
  for (std::uint32_t w : {24u, 161u}) {
    CAPTURE(w);
    const std::uint32_t h = w * 3 / 4;
    auto params = synth::preset("tiny");
    params.width = w;
    params.height = h;
    const auto f = synth::SceneGenerator(params).render(3);
    const float fw = static_cast<float>(w), fh = static_cast<float>(h);
    const CameraIntrinsics cam{1.2f * fw, 1.2f * fw, fw / 2.0f, fh / 2.0f, w, h};
    const auto p = depth_to_points_reference(cam, f.depth_m, {0.01f, 1.0f});
    const auto n = estimate_normals_reference(p, w, h);
    std::vector<std::uint32_t> ex(p.size());
    for (std::size_t i = 0; i < ex.size(); ++i)
      ex[i] = (i * 7919) % 13 == 0 || f.labels[i] == synth::kTool;
    const auto ref = frame_attributes_reference(p, n, ex, w, h, 3, cam.fx);
    auto pi = image_of(ctx, cam, p), ni = image_of(ctx, cam, n);
    engine::Image ai(ctx, w, h, engine::ImageFormat::rgba32f);
    engine::TypedBuffer<std::uint32_t> exb(ctx, std::span<const std::uint32_t>(ex));
    const FrameAttributesKernel k(ctx);
    engine::Recorder rec(ctx);
    rec.begin();
    k.record(rec, pi, ni, exb.buffer(), ai, 3, cam.fx);
    rec.submit_and_wait();
    CHECK(max_diff(pi.download<glm::vec4>(), ref.points) == 0.0f);
    CHECK(max_diff(ni.download<glm::vec4>(), ref.normals) == 0.0f);
    CHECK(max_diff(ai.download<glm::vec4>(), ref.attributes) < 1e-6f);
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}
