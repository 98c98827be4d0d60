// Semantic-SuPer end to end: the morphing loss pulls a model that is mis-registered against its
// segmentation back into place (and nothing else does, on a scene whose geometry cannot tell);
// classes that vanish from frames or appear late break nothing; method presets.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>

#include "gpu_test_support.h"
#include "semsuper/synth/synth.h"
#include "semsuper/tracker/semantics.h"
#include "semsuper/tracker/tracker.h"

using namespace semsuper;
using namespace semsuper::tracker;

namespace {

// The tracker's intrinsics for a synthetic scene.
CameraIntrinsics camera_of(const synth::SceneGenerator& gen) {
  return test::intrinsics_of(gen.camera());
}

// A flat, textureless plane 0.1 m away, seen by a 160x120 camera: point-to-plane ICP cannot see
// sliding within it. Class 1 left of column `boundary`, class 2 right of it.
struct PlaneFrame {
  std::vector<float> depth, rgb;
  std::vector<std::uint8_t> labels, excluded;
};
constexpr std::uint32_t kW = 160, kH = 120;
const CameraIntrinsics kCam{150.0f, 150.0f, 79.5f, 59.5f, kW, kH};

PlaneFrame plane(std::uint32_t boundary) {
  PlaneFrame f;
  const std::size_t n = std::size_t{kW} * kH;
  f.depth.assign(n, 0.1f);
  f.rgb.assign(3 * n, 0.5f);
  f.excluded.assign(n, 0);
  f.labels.resize(n);
  for (std::size_t i = 0; i < n; ++i) f.labels[i] = (i % kW) < boundary ? 1 : 2;
  return f;
}

struct PullBack {
  double shift_px = 0;      // mean horizontal motion of class-2 surfels' projections
  double mislabelled = 0;   // fraction of surfels whose pixel shows another class
  double mislabelled0 = 0;  // the same before the frame was tracked
};

// A surfel within 0.01 px of a pixel edge counts as labelled by either pixel: the morph term
// aims at the region's edge, half a pixel from the edge surfels' centres, and which side of
// x.5 a solver ends on is rounding.
double mislabelled_fraction(const SurfelArrays& s, const PlaneFrame& f) {
  std::size_t bad = 0, all = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    ClassScores sc{};
    sc[0] = s.scores[i];
    const glm::vec3 p(s.positions[i]);
    const double x = kCam.fx * p.x / p.z + kCam.cx;
    const long v = std::lround(kCam.fy * p.y / p.z + kCam.cy);
    if (v < 0 || v >= static_cast<long>(kH)) continue;
    bool inside = false, right = false;
    for (const double dx : {-0.01, 0.01}) {
      const long u = std::lround(x + dx);
      if (u < 0 || u >= static_cast<long>(kW)) continue;
      inside = true;
      right = right || f.labels[static_cast<std::size_t>(v) * kW + static_cast<std::size_t>(u)] ==
                           argmax_class(sc, 1);
    }
    if (!inside) continue;
    ++all;
    bad += !right;
  }
  return static_cast<double>(bad) / static_cast<double>(std::max<std::size_t>(all, 1));
}

// Frame 0 with the boundary at column 80, frame 1 with it at 84: the class-2 tissue slid 4 px
// (within the morph term's 5 px reach).
PullBack slide(const TrackerParams& params) {
  auto& ctx = test::gpu();
  Tracker tr(ctx, kCam, params);
  const PlaneFrame f0 = plane(80), f1 = plane(84);
  REQUIRE(tr.track({f0.depth, f0.rgb, f0.excluded, f0.labels, {}, 3}).status ==
          FrameStatus::initialised);
  const SurfelArrays before = tr.snapshot();
  PullBack out;
  out.mislabelled0 = mislabelled_fraction(before, f1);
  const auto r = tr.track({f1.depth, f1.rgb, f1.excluded, f1.labels, {}, 3});
  REQUIRE(r.status == FrameStatus::tracked);
  const SurfelArrays after = tr.snapshot();
  REQUIRE(after.size() == before.size());  // no fusion: same surfels, same order
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < after.size(); ++i) {
    if (before.scores[i].z < 0.5f) continue;  // class 2
    const glm::vec3 a(after.positions[i]), b(before.positions[i]);
    sum += (kCam.fx * a.x / a.z) - (kCam.fx * b.x / b.z);
    ++n;
  }
  out.shift_px = sum / static_cast<double>(n);
  out.mislabelled = mislabelled_fraction(after, f1);
  return out;
}

}  // namespace

TEST_CASE("tracker: the morph term pulls a model mis-registered against its segmentation back",
          "[tracker][semantic]") {
  TrackerParams with = method_preset("semantic-super");
  with.fuse = false;
  TrackerParams without = with;
  without.semantic.morph_weight = 0.0;
  const PullBack on = slide(with), off = slide(without);
  INFO("morph on: shift " << on.shift_px << " px, mislabelled " << on.mislabelled0 << " -> "
                          << on.mislabelled);
  INFO("morph off: shift " << off.shift_px << " px, mislabelled " << off.mislabelled0 << " -> "
                           << off.mislabelled);
  CHECK(on.mislabelled0 > 0.02);  // 4 of ~150 columns
  // The 4 px slide recovered, less the half pixel between the edge surfels' centres and the
  // region's edge (the morph aims at the edge).
  CHECK(on.shift_px > 3.0);
  CHECK(on.shift_px < 4.5);
  CHECK(on.mislabelled < 0.1 * on.mislabelled0);
  CHECK(std::abs(off.shift_px) < 1.0);  // ICP alone cannot see the slide
  CHECK(off.mislabelled > 0.8 * off.mislabelled0);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: a class missing from frames and one appearing late break nothing",
          "[tracker][semantic]") {
  auto& ctx = test::gpu();
  auto sp = synth::preset("tiny", true);
  sp.frames = 8;
  const synth::SceneGenerator gen(sp);
  const auto ci = gen.camera();
  const CameraIntrinsics cam = camera_of(gen);
  Tracker tr(ctx, cam, method_preset("semantic-super"));
  const std::size_t n = std::size_t{ci.width} * ci.height;
  for (std::uint32_t k = 0; k < sp.frames; ++k) {
    auto f = gen.render(k);
    // 5 classes: class 4 ("late") takes over part of the lower sheet from frame 5 on; the
    // upper band (class 1) is relabelled lower in frames 2-3, so class 1 has no pixel there.
    std::vector<float> prob(5 * n, 0.0f);
    std::vector<std::uint8_t> labels(f.labels);
    for (std::size_t i = 0; i < n; ++i) {
      if (k >= 2 && k <= 3 && labels[i] == synth::kUpperTissue) labels[i] = synth::kLowerTissue;
      if (k >= 5 && labels[i] == synth::kLowerTissue && (i % ci.width) < ci.width / 3)
        labels[i] = 4;
      prob[labels[i] * n + i] = 1.0f;
    }
    std::vector<std::uint8_t> excluded(n);
    for (std::size_t i = 0; i < n; ++i) excluded[i] = labels[i] == synth::kTool;
    // Frame 6 comes without any semantics at all.
    const bool semantic = k != 6;
    const auto r = tr.track(
        {f.depth_m, f.rgb.pixels, excluded,
         semantic ? std::span<const std::uint8_t>(labels) : std::span<const std::uint8_t>(),
         semantic ? std::span<const float>(prob) : std::span<const float>(), semantic ? 5u : 0u});
    CAPTURE(k);
    CHECK((r.status == FrameStatus::tracked || r.status == FrameStatus::initialised));
    CHECK(std::isfinite(r.cost_after));
  }
  const auto s = tr.snapshot();
  REQUIRE(s.class_groups == 2);
  for (std::size_t i = 0; i < s.size(); i += 97) {
    float sum = 0;
    for (int g = 0; g < 2; ++g)
      for (int c = 0; c < 4; ++c) sum += s.scores[2 * i + g][c];
    REQUIRE(std::abs(sum - 1.0f) < 1e-3f);
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("method presets: names and the terms they switch on", "[tracker][semantic]") {
  CHECK(method_names() == std::vector<std::string>{"super", "nosoftlabel", "semantic-super"});
  const auto super = method_preset("super");
  CHECK(!super.semantic.any());
  CHECK(!super.graph.semantic_graph);
  const auto hard = method_preset("nosoftlabel");
  CHECK(hard.graph.semantic_graph);
  CHECK(hard.semantic.icp == SemanticIcp::same_label);
  CHECK(hard.semantic.morph_weight > 0);
  const auto soft = method_preset("semantic-super");
  CHECK(soft.semantic.soft_skinning);
  CHECK(soft.semantic.icp == SemanticIcp::jsd);
  CHECK(soft.semantic.morph_weight > 0);
  CHECK(soft.semantic.morph_soft_labels);
  CHECK(!hard.semantic.morph_soft_labels);
  CHECK(!soft.graph.semantic_graph);
  CHECK_THROWS_AS(method_preset("semantic_super"), std::invalid_argument);
}

TEST_CASE("tracker: semantic-super is deterministic (compact morph rows are sorted)",
          "[tracker][semantic]") {
  auto& ctx = test::gpu();
  auto sp = synth::preset("tiny", true);
  sp.frames = 5;
  const synth::SceneGenerator gen(sp);
  const CameraIntrinsics cam = camera_of(gen);
  auto run = [&] {
    Tracker tr(ctx, cam, method_preset("semantic-super"));
    std::uint32_t morph_terms = 0;
    for (std::uint32_t k = 0; k < sp.frames; ++k) {
      const auto f = gen.render(k);
      std::vector<std::uint8_t> excluded(f.labels.size());
      for (std::size_t i = 0; i < excluded.size(); ++i) excluded[i] = f.labels[i] == synth::kTool;
      morph_terms += tr.track({f.depth_m, f.rgb.pixels, excluded, f.labels, f.probabilities, 4})
                         .morph_residuals;
    }
    return std::pair{tr.snapshot().positions, morph_terms};
  };
  const auto [a, terms_a] = run();
  const auto [b, terms_b] = run();
  CHECK(terms_a > 0);  // the morph term took part
  CHECK(terms_a == terms_b);
  REQUIRE(a.size() == b.size());
  CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

namespace {
// A flat plane whose texture slides 2 px sideways between frames: depth (and so ICP) sees no
// motion, the image does.
double render_pull(const TrackerParams& params) {
  auto& ctx = test::gpu();
  Tracker tr(ctx, kCam, params);
  auto textured = [](float shift_px) {
    PlaneFrame f = plane(80);
    for (std::uint32_t y = 0; y < kH; ++y)
      for (std::uint32_t x = 0; x < kW; ++x) {
        const float u = static_cast<float>(x) - shift_px, v = static_cast<float>(y);
        const float t =
            0.5f + 0.2f * std::sin(0.9f * u + 0.4f * v) + 0.2f * std::cos(0.3f * u - 1.0f * v);
        for (int c = 0; c < 3; ++c) f.rgb[3 * (std::size_t{y} * kW + x) + c] = t;
      }
    return f;
  };
  const PlaneFrame f0 = textured(0.0f), f1 = textured(2.0f);
  REQUIRE(tr.track({f0.depth, f0.rgb, f0.excluded, {}, {}, 0}).status == FrameStatus::initialised);
  const SurfelArrays before = tr.snapshot();
  const auto r = tr.track({f1.depth, f1.rgb, f1.excluded, {}, {}, 0});
  REQUIRE(r.status == FrameStatus::tracked);
  const SurfelArrays after = tr.snapshot();
  REQUIRE(after.size() == before.size());
  double sum = 0;
  for (std::size_t i = 0; i < after.size(); ++i) {
    const glm::vec3 a(after.positions[i]), b(before.positions[i]);
    sum += (kCam.fx * a.x / a.z) - (kCam.fx * b.x / b.z);
  }
  return sum / static_cast<double>(after.size());
}
}  // namespace

TEST_CASE("tracker: the render loss follows a texture sliding over a flat plane",
          "[tracker][render-loss]") {
  TrackerParams with = method_preset("super");
  with.fuse = false;
  with.render.weight = kPresetRenderWeight;
  TrackerParams without = with;
  without.render.weight = 0.0;
  const double on = render_pull(with), off = render_pull(without);
  INFO("mean surfel motion: " << on << " px with the render loss, " << off << " px without");
  CHECK(on > 1.2);  // of the 2 px slide
  CHECK(on < 2.5);
  CHECK(std::abs(off) < 0.3);  // point-to-plane ICP cannot see it
  REQUIRE_NO_VALIDATION_MESSAGES();
}
