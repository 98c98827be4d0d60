// The splat renderer (splat_depth + splat_shade) against its CPU reference and against geometry
// worked out by hand: exact index maps on designed scenes, tolerances on shaded values,
// virtual cameras.
#include <catch2/catch.hpp>

#include <glm/geometric.hpp>

#include <cmath>
#include <random>
#include <tuple>

#include "gpu_test_support.h"
#include "semsuper/tracker/splat_renderer.h"

using namespace semsuper;
using namespace semsuper::tracker;

namespace {

CameraIntrinsics camera(std::uint32_t w, std::uint32_t h) {
  CameraIntrinsics c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = 200.0f;
  c.cx = 0.5f * static_cast<float>(w) - 0.5f;
  c.cy = 0.5f * static_cast<float>(h) - 0.5f;
  return c;
}

void add(SurfelArrays& s, glm::vec3 p, float r, glm::vec3 n, glm::vec3 colour,
         std::uint32_t label) {
  s.positions.emplace_back(p, r);
  s.normals.emplace_back(glm::normalize(n), 3.0f + static_cast<float>(s.size()));
  s.colours.emplace_back(colour, 0.0f);
  s.node_ids.emplace_back(0u);
  s.weights.emplace_back(1, 0, 0, 0);
  for (std::uint32_t g = 0; g < s.class_groups; ++g) {
    glm::vec4 v(0.02f);
    if (label / 4 == g) v[label % 4] = 0.9f;
    s.scores.push_back(v);
  }
}

// A bumpy sheet of many overlapping surfels with random sizes and labels, plus loose discs.
SurfelArrays random_scene(std::uint32_t seed, std::size_t count) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), u01(0.0f, 1.0f);
  SurfelArrays s;
  s.class_groups = 2;
  for (std::size_t k = 0; k < count; ++k) {
    const float x = 0.05f * u(rng), y = 0.04f * u(rng);
    const float z = 0.12f + 0.01f * std::sin(60 * x) * std::cos(50 * y) + 0.002f * u(rng);
    const glm::vec3 n(-0.6f * std::cos(60 * x) * std::cos(50 * y) + 0.3f * u(rng),
                      0.5f * std::sin(60 * x) * std::sin(50 * y) + 0.3f * u(rng), -1.0f);
    add(s, {x, y, z}, 0.0003f + 0.0012f * u01(rng), n, {u01(rng), u01(rng), u01(rng)},
        static_cast<std::uint32_t>(rng() % 6));
  }
  return s;
}

const Palette kPalette = make_palette(std::vector<std::array<std::uint8_t, 3>>{
    {200, 40, 40}, {40, 200, 40}, {40, 40, 200}, {200, 200, 40}, {40, 200, 200}, {200, 40, 200}});

struct Comparison {
  std::size_t index_mismatch = 0, hits = 0;
  float max_shade_diff = 0, max_depth_diff = 0;
};
Comparison compare(const SplatImages& a, const SplatImages& b) {
  Comparison c;
  for (std::size_t i = 0; i < a.index.size(); ++i) {
    if (a.index[i] != b.index[i]) {
      ++c.index_mismatch;
      continue;
    }
    if (a.index[i] == kNoSurfel) continue;
    ++c.hits;
    c.max_depth_diff = std::max(c.max_depth_diff, std::abs(a.depth[i] - b.depth[i]));
    const bool full = !a.semantic.empty() && !b.semantic.empty();  // not colour_only
    for (int k = 0; k < 4; ++k) {
      c.max_shade_diff = std::max({c.max_shade_diff, std::abs(a.colour[i][k] - b.colour[i][k]),
                                   std::abs(a.attributes[i][k] - b.attributes[i][k])});
      if (full)
        c.max_shade_diff =
            std::max({c.max_shade_diff, std::abs(a.semantic[i][k] - b.semantic[i][k]),
                      std::abs(a.normal_depth[i][k] - b.normal_depth[i][k])});
    }
  }
  return c;
}

}  // namespace

TEST_CASE("splat renderer: overlapping discs, exact index map, the nearest wins",
          "[kernel][render]") {
  auto& ctx = test::gpu();
  const auto cam = camera(64, 48);
  SurfelArrays s;
  s.class_groups = 1;
  // Radii give footprints of 6.3, 8.7 and 10.1 px (no pixel centre on an edge).
  add(s, {0.0f, 0.0f, 0.14f}, 0.14f * 10.1f / 200.0f, {0, 0, -1}, {1, 0, 0}, 2);   // far, large
  add(s, {0.004f, 0.0f, 0.10f}, 0.10f * 6.3f / 200.0f, {0, 0, -1}, {0, 1, 0}, 0);  // near
  add(s, {-0.005f, 0.003f, 0.12f}, 0.12f * 8.7f / 200.0f, {0.3f, 0.2f, -1}, {0, 0, 1}, 1);
  SplatRenderer renderer(ctx, cam.width, cam.height);
  const RenderView view{cam};
  const auto gpu = renderer.render(s, view, kPalette);
  const auto ref = splat_render_reference(view, {}, s, kPalette);
  REQUIRE_NO_VALIDATION_MESSAGES();
  CHECK(gpu.index == ref.index);
  const auto c = compare(gpu, ref);
  CHECK(c.max_shade_diff < 1e-5f);

  // By hand: disc k covers pixel (x, y) of a fronto-parallel disc when its distance to the
  // projected centre is within f r / z.
  auto at = [&](int x, int y) { return gpu.index[static_cast<std::size_t>(y) * cam.width + x]; };
  auto centre = [&](std::size_t k) {
    const glm::vec3 p(s.positions[k]);
    return glm::ivec2(static_cast<int>(std::lround(cam.fx * p.x / p.z + cam.cx)),
                      static_cast<int>(std::lround(cam.fy * p.y / p.z + cam.cy)));
  };
  CHECK(at(centre(1).x, centre(1).y) == 1u);  // the near disc hides the far one
  CHECK(at(0, 0) == kNoSurfel);
  CHECK(at(centre(0).x, centre(0).y - 9) == 0u);  // only the far disc reaches here
  CHECK(at(centre(0).x, centre(0).y - 11) == kNoSurfel);
  std::size_t far_pixels = 0;
  for (auto i : gpu.index) far_pixels += i == 0u;
  CHECK(far_pixels > 100);
  // Shading: the near disc faces the viewer; its label 0 colour at the centre pixel is lit
  // almost fully; depth is the disc's.
  const std::size_t ci = static_cast<std::size_t>(centre(1).y) * cam.width + centre(1).x;
  CHECK(gpu.depth[ci] == Approx(0.10f).margin(1e-4));
  CHECK(gpu.colour[ci] == glm::vec4(0, 1, 0, 1));
  CHECK(gpu.attributes[ci].x == 0.0f);
  CHECK(gpu.semantic[ci].r == Approx(200 / 255.0f).epsilon(0.01));
  CHECK(gpu.normal_depth[ci].z == Approx(-1.0f).margin(1e-5));
}

TEST_CASE("splat renderer matches its reference on dense random surfel maps and orbit views",
          "[kernel][render]") {
  auto& ctx = test::gpu();
  const auto s = random_scene(7, 20000);
  // Both visibility kernels: splat_depth64 (one pass, 64-bit atomics; lavapipe has them) and
  // splat_depth (two passes), each against the reference.
  for (const auto& [w, h, one_pass] : {std::tuple{160u, 120u, true}, std::tuple{13u, 7u, true},
                                       std::tuple{160u, 120u, false}, std::tuple{13u, 7u, false}}) {
    const auto cam = camera(w, h);
    SplatRenderer renderer(ctx, w, h, one_pass);
    if (one_pass) CHECK(renderer.one_pass() == ctx.info().limits.buffer_int64_atomics);
    for (const float yaw : {0.0f, 35.0f, -70.0f}) {
      INFO(w << "x" << h << ", yaw " << yaw << (renderer.one_pass() ? ", splat_depth64" : ""));
      const auto view = RenderView::orbit(cam, {0, 0, 0.12f}, 0.13f, yaw, yaw == 0 ? 0 : 20.0f);
      const auto gpu = renderer.render(s, view, kPalette);
      const auto ref = splat_render_reference(view, {}, s, kPalette);
      REQUIRE_NO_VALIDATION_MESSAGES();
      const auto c = compare(gpu, ref);
      // Only depth ties at the last bit may differ (measured on lavapipe: none, bit-identical).
      CHECK(c.index_mismatch <= gpu.index.size() / 1000);
      CHECK(c.max_shade_diff < 1e-4f);
      CHECK(c.max_depth_diff < 1e-6f);
      if (w == 160) CHECK(c.hits > gpu.index.size() / 4);  // the sheet fills most of the view
    }
  }
  SECTION("one-pass (64-bit atomics) and two-pass visibility give the same images") {
    const auto cam = camera(160, 120);
    SplatRenderer one(ctx, 160, 120), two(ctx, 160, 120, false);
    CHECK(!two.one_pass());
    CHECK(one.one_pass() == ctx.info().limits.buffer_int64_atomics);
    for (const float yaw : {0.0f, 35.0f}) {
      const auto view = RenderView::orbit(cam, {0, 0, 0.12f}, 0.13f, yaw, yaw == 0 ? 0 : 20.0f);
      const auto a = one.render(s, view, kPalette), b = two.render(s, view, kPalette);
      CHECK(a.index == b.index);
      CHECK(a.depth == b.depth);
      CHECK(a.colour == b.colour);
      CHECK(a.attributes == b.attributes);
    }
    REQUIRE_NO_VALIDATION_MESSAGES();
  }
  SECTION("colour_only: index, depth, colour and label as in the full shading, nothing else") {
    const auto cam = camera(160, 120);
    SplatRenderer renderer(ctx, 160, 120);
    SplatSettings lean;
    lean.colour_only = true;
    const auto view = RenderView::orbit(cam, {0, 0, 0.12f}, 0.13f, 35.0f, 20.0f);
    const auto full = renderer.render(s, view, kPalette);
    const auto a = renderer.render(s, view, kPalette, lean);
    const auto ref = splat_render_reference(view, lean, s, kPalette);
    REQUIRE_NO_VALIDATION_MESSAGES();
    CHECK(a.semantic.empty());
    CHECK(a.normal_depth.empty());
    CHECK(ref.semantic.empty());
    CHECK(a.index == full.index);
    CHECK(a.depth == full.depth);
    CHECK(a.colour == full.colour);
    const auto c = compare(a, ref);
    CHECK(c.index_mismatch <= a.index.size() / 1000);
    CHECK(c.max_shade_diff < 1e-4f);
    CHECK(c.max_depth_diff < 1e-6f);
    std::size_t labelled = 0;
    for (std::size_t i = 0; i < a.index.size(); ++i) {
      REQUIRE(a.attributes[i].x == full.attributes[i].x);
      if (a.index[i] == kNoSurfel) continue;
      CHECK(a.attributes[i] == glm::vec4(full.attributes[i].x, 0.0f, 0.0f, 1.0f));
      labelled += a.attributes[i].x < 255.0f;
    }
    CHECK(labelled > a.index.size() / 4);
  }
  SECTION("rendering is deterministic") {
    SplatRenderer renderer(ctx, 160, 120);
    const RenderView view{camera(160, 120)};
    const auto a = renderer.render(s, view, kPalette), b = renderer.render(s, view, kPalette);
    CHECK(a.index == b.index);
  }
}

TEST_CASE("splat renderer: orbit cameras look at their target, and nothing breaks on edge cases",
          "[kernel][render]") {
  auto& ctx = test::gpu();
  const auto cam = camera(41, 31);
  SurfelArrays s;
  add(s, {0.01f, -0.005f, 0.1f}, 0.0008f, {0, 0, -1}, {1, 1, 1}, 0);
  SplatRenderer renderer(ctx, cam.width, cam.height);
  for (const float yaw : {0.0f, 30.0f, 60.0f, -45.0f}) {
    const auto view = RenderView::orbit(cam, glm::vec3(s.positions[0]), 0.08f, yaw, 15.0f);
    const auto img = renderer.render(s, view, kPalette);
    INFO("yaw " << yaw);
    CHECK(img.index[15 * 41 + 20] == 0u);  // the target at the image centre
    CHECK(img.depth[15 * 41 + 20] == Approx(0.08f).epsilon(0.02));
    CHECK(img.attributes[15 * 41 + 20].x == 255.0f);  // no scores: no label
  }
  // Behind the camera, edge-on, empty: no hits, no validation messages.
  SurfelArrays edge;
  add(edge, {0, 0, -0.1f}, 0.001f, {0, 0, -1}, {1, 1, 1}, 0);
  add(edge, {0, 0, 0.1f}, 0.001f, {1, 0, 0}, {1, 1, 1}, 0);  // edge-on: only its centre pixel
  const auto e = renderer.render(edge, RenderView{cam}, kPalette);
  std::size_t hits = 0;
  for (auto i : e.index) hits += i != kNoSurfel;
  CHECK(hits <= 1);
  const auto none = renderer.render(SurfelArrays{}, RenderView{cam}, kPalette);
  for (auto i : none.index) CHECK(i == kNoSurfel);
  REQUIRE_NO_VALIDATION_MESSAGES();
}
