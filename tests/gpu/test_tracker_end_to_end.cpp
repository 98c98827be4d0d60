// The SuPer tracker end to end on the synthetic `tiny` scene: it does not drift on a static
// scene (nor semantic-super on a noisy one, at 320x240), follows a deforming one better than
// standing still, is deterministic, and reports a frame without depth and goes on.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>

#include "gpu_test_support.h"
#include "semsuper/synth/synth.h"
#include "semsuper/tracker/tracker.h"

using namespace semsuper;

namespace {

struct Outcome {
  double error = 0, no_motion = 0;  // mean px over visible ground truth after frame 0
  std::vector<tracker::FrameResult> frames;
  std::vector<float> predictions;  // x, y per point per frame (for determinism)
};

// Tracks `params` frames; ground-truth points are bound at frame 0 (all are visible there) and
// predicted as the bound surfel's projection plus the binding offset.
// `edit_depth(k, depth)` may change frame k's depth before tracking.
using DepthEdit = std::function<void(std::uint32_t, std::vector<float>&)>;
Outcome run(const synth::SynthParams& sp, std::optional<std::uint32_t> blank_frame = std::nullopt,
            const tracker::TrackerParams& params = {}, const DepthEdit& edit_depth = {},
            engine::Context* context = nullptr) {
  auto& ctx = context ? *context : test::gpu();
  const synth::SceneGenerator gen(sp);
  const auto ci = gen.camera();
  const tracker::CameraIntrinsics cam = test::intrinsics_of(ci);
  tracker::Tracker tr(ctx, cam, params);
  Outcome out;
  std::vector<std::int64_t> ids;
  std::vector<glm::vec2> offset, first;
  double err_sum = 0, still_sum = 0;
  std::size_t n = 0;
  for (std::uint32_t k = 0; k < sp.frames; ++k) {
    auto f = gen.render(k);
    if (blank_frame && *blank_frame == k) std::fill(f.depth_m.begin(), f.depth_m.end(), 0.0f);
    if (edit_depth) edit_depth(k, f.depth_m);
    std::vector<std::uint8_t> excluded(f.labels.size());
    for (std::size_t i = 0; i < excluded.size(); ++i) excluded[i] = f.labels[i] == synth::kTool;
    out.frames.push_back(
        tr.track({f.depth_m, f.rgb.pixels, excluded, f.labels, f.probabilities, 4}));
    if (k == 0) {
      for (const auto& t : f.track_points) first.emplace_back(t.x, t.y);
      ids = tr.bind(first, 0.01f * tr.params().scene_scale);  // 1 cm at 5-20 cm
      const auto at = tr.project(ids);
      for (std::size_t p = 0; p < ids.size(); ++p)
        offset.push_back(at[p] ? first[p] - *at[p] : glm::vec2(0));
      continue;
    }
    const auto now = tr.project(ids);
    for (std::size_t p = 0; p < ids.size(); ++p) {
      const glm::vec2 pred = now[p] ? *now[p] + offset[p] : first[p];
      out.predictions.insert(out.predictions.end(), {pred.x, pred.y});
      const auto& g = f.track_points[p];
      if (!g.visible) continue;
      err_sum += std::hypot(double(pred.x - g.x), double(pred.y - g.y));
      still_sum += std::hypot(double(first[p].x - g.x), double(first[p].y - g.y));
      ++n;
    }
  }
  out.error = err_sum / static_cast<double>(n);
  out.no_motion = still_sum / static_cast<double>(n);
  return out;
}

}  // namespace

TEST_CASE("tracker: no drift on a static scene", "[tracker][e2e]") {
  auto p = synth::preset("tiny");
  p.frames = 6;
  p.push_amplitude_m = p.tug_amplitude_m = 0;
  p.depth_noise_m = 0;
  const auto o = run(p);
  for (std::size_t k = 1; k < o.frames.size(); ++k)
    CHECK(o.frames[k].status == tracker::FrameStatus::tracked);
  CHECK(o.no_motion == 0.0);
  CHECK(o.error < 0.05);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: semantic-super holds a still scene with noisy depth and segmentation",
          "[tracker][e2e]") {
  // lab at 320x240, nothing moving. Point-to-plane ICP does not hold a surface in place along
  // itself and the graph's class decoupling lets each part wander: without the flow term the
  // points walk away (0.3 -> 0.7 px in 15 frames); the flow from the rendered model holds them
  // (0.1-0.2 px; docs/results.md, "A scene that does not move").
  auto p = synth::preset("lab", true);
  p.width = 320;
  p.height = 240;
  p.frames = 12;
  p.push_amplitude_m = p.tug_amplitude_m = 0;
  const auto params = tracker::method_preset("semantic-super");
  auto no_flow = params;
  no_flow.flow.weight = 0;
  const auto held = run(p, std::nullopt, params);
  const auto walked = run(p, std::nullopt, no_flow);
  CAPTURE(held.error, walked.error);
  CHECK(held.no_motion == 0.0);
  for (std::size_t k = 1; k < held.frames.size(); ++k)
    CHECK(held.frames[k].status == tracker::FrameStatus::tracked);
  CHECK(held.error < 0.25);
  CHECK(walked.error > 2.0 * held.error);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: follows the tissue pushed from below better than standing still",
          "[tracker][e2e]") {
  auto p = synth::preset("tiny");
  p.frames = 12;
  p.tug_amplitude_m = 0;  // the grasper's tangential tug is the hard case: see docs/results.md
  p.depth_noise_m = 0;
  const auto o = run(p);
  CAPTURE(o.error, o.no_motion);
  CHECK(o.no_motion > 0.15);
  CHECK(o.error < 0.85 * o.no_motion);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: two runs on the same input give identical tracks", "[tracker][e2e]") {
  auto p = synth::preset("tiny");
  p.frames = 5;
  const auto a = run(p), b = run(p);
  CHECK(a.predictions == b.predictions);
  REQUIRE(a.frames.size() == b.frames.size());
  for (std::size_t k = 0; k < a.frames.size(); ++k) {
    CHECK(a.frames[k].surfels == b.frames[k].surfels);
    CHECK(a.frames[k].cost_after == b.frames[k].cost_after);
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}

// Where the host maps the device's memory (lavapipe) the solver reads the terms' rows in place
// while later evaluations write other buffers; Levenberg-Marquardt with the same-pairs test
// keeps the most evaluations alive (the current one, each trial). A buffer reused too early
// would change the tracks.
TEST_CASE("tracker: rows read in place and rows copied give identical tracks", "[tracker][e2e]") {
  auto p = synth::preset("tiny");
  p.frames = 4;
  tracker::TrackerParams params;
  params.solver.optimiser = tracker::SolverParams::Optimiser::lm;
  params.solver.accept = tracker::SolverParams::Accept::same_pairs;
  params.flow.weight = 0.3;  // a second term with rows in place
  engine::ContextOptions o;
  o.read_in_place = false;
  engine::Context copies(o);
  const auto a = run(p, std::nullopt, params), b = run(p, std::nullopt, params, {}, &copies);
  CHECK(a.predictions == b.predictions);
  REQUIRE(a.frames.size() == b.frames.size());
  std::uint32_t rejected = 0;
  for (std::size_t k = 0; k < a.frames.size(); ++k) {
    CHECK(a.frames[k].cost_after == b.frames[k].cost_after);
    CHECK(a.frames[k].evaluations == b.frames[k].evaluations);
    if (a.frames[k].evaluations > a.frames[k].lm_iterations + 1)  // iterations + rejections + 1
      rejected += a.frames[k].evaluations - a.frames[k].lm_iterations - 1;
  }
  CHECK(rejected > 0);  // trials were rejected: the current evaluation outlived later ones
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: a frame without depth is reported and tracking goes on", "[tracker][e2e]") {
  auto p = synth::preset("tiny");
  p.frames = 6;
  const auto o = run(p, 3u);
  CHECK(o.frames[0].status == tracker::FrameStatus::initialised);
  CHECK(o.frames[3].status == tracker::FrameStatus::no_valid_pixels);
  CHECK(o.frames[3].surfels == o.frames[2].surfels);  // the model is kept as it was
  CHECK(o.frames[4].status == tracker::FrameStatus::tracked);
  CHECK(o.frames[5].status == tracker::FrameStatus::tracked);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: hard semantic skinning follows the tugged layer far better than SuPer",
          "[tracker][e2e]") {
  // The upper band slides over the lower sheet. One ED graph over both couples them, so SuPer
  // cannot beat standing still by much; a class-aware graph (NoSoftLabel) decouples them.
  auto p = synth::preset("tiny");
  p.frames = 12;
  const auto super = run(p);
  tracker::TrackerParams semantic;
  semantic.graph.semantic_graph = true;
  const auto nsl = run(p, std::nullopt, semantic);
  CAPTURE(super.error, nsl.error, nsl.no_motion);
  CHECK(nsl.no_motion > 1.0);
  CHECK(nsl.error < 0.75 * nsl.no_motion);
  CHECK(nsl.error < 0.8 * super.error);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: the graph grows over tissue first seen after frame 0", "[tracker][e2e]") {
  // Frame 0 has no depth in the right 40 % of the image (as behind a tool or a specular patch);
  // from frame 1 on that tissue is seen. Without growth no node reaches most of it, so it never
  // enters the model; with growth new nodes and surfels cover it and tracking goes on.
  auto p = synth::preset("tiny");
  p.frames = 6;
  const std::uint32_t w = p.width;
  const DepthEdit hide_right = [w](std::uint32_t k, std::vector<float>& depth) {
    if (k != 0) return;
    for (std::size_t i = 0; i < depth.size(); ++i)
      if (i % w >= w * 6 / 10) depth[i] = 0.0f;
  };
  tracker::TrackerParams fixed;
  fixed.graph.grow = false;
  const auto grown = run(p, std::nullopt, {}, hide_right);
  const auto stuck = run(p, std::nullopt, fixed, hide_right);
  const auto full = run(p);
  INFO("nodes: full " << full.frames.back().nodes << ", grown " << grown.frames.back().nodes
                      << ", fixed " << stuck.frames.back().nodes << "; surfels: full "
                      << full.frames.back().surfels << ", grown " << grown.frames.back().surfels
                      << ", fixed " << stuck.frames.back().surfels);
  CHECK(grown.frames[0].nodes == stuck.frames[0].nodes);
  CHECK(grown.frames[1].nodes > grown.frames[0].nodes * 13 / 10);
  CHECK(stuck.frames.back().nodes == stuck.frames[0].nodes);
  CHECK(grown.frames.back().surfels > stuck.frames.back().surfels * 12 / 10);
  CHECK(grown.frames.back().surfels > full.frames.back().surfels * 9 / 10);
  for (std::size_t k = 1; k < grown.frames.size(); ++k)
    CHECK(grown.frames[k].status == tracker::FrameStatus::tracked);
  INFO("error px: full " << full.error << ", grown " << grown.error << ", fixed " << stuck.error
                         << ", no motion " << full.no_motion);
  CHECK(grown.error < full.error + 0.25);  // the grown part tracks like the rest
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: a scene at 1 m tracks with the default parameters (scene scale)",
          "[tracker][e2e]") {
  // The same images with every depth 10x: a scene about 1 m away, the same pixel motion.
  auto p = synth::preset("tiny");
  p.frames = 8;
  // The lengths are what scales; the flow term works in pixels and is left out here (at 160x120
  // it does not help: docs/flow.md).
  auto params = tracker::method_preset("semantic-super");
  params.flow.weight = 0;
  const auto near = run(p, std::nullopt, params);
  const DepthEdit far = [](std::uint32_t, std::vector<float>& d) {
    for (auto& z : d) z *= 10.0f;
  };
  const auto at_1m = run(p, std::nullopt, params, far);
  auto literal = params;
  literal.scene_scale = 1.0f;  // the lengths as written: tuned for 5-20 cm
  const auto unscaled = run(p, std::nullopt, literal, far);
  INFO("near " << near.error << " px, at 1 m " << at_1m.error << " px, at 1 m unscaled "
               << unscaled.error << " px, no motion " << near.no_motion << " px");
  for (std::size_t k = 1; k < at_1m.frames.size(); ++k)
    CHECK(at_1m.frames[k].status == tracker::FrameStatus::tracked);
  CHECK(at_1m.error < 0.8 * at_1m.no_motion);
  CHECK(at_1m.error < near.error * 1.2 + 0.05);
  CHECK(unscaled.error > 0.95 * at_1m.no_motion);  // without the scale it barely moves
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: the scene scale waits for the first frame with depth", "[tracker][e2e]") {
  // A 1 m scene whose first two frames have no depth (a camera starting up): the scale is
  // decided by frame 2, the first with depth, as if the recording started there.
  const synth::SceneGenerator gen([] {
    auto p = synth::preset("tiny");
    p.frames = 4;
    return p;
  }());
  auto params = tracker::method_preset("super");
  tracker::Tracker tr(test::gpu(), test::intrinsics_of(gen.camera()), params);
  CHECK(tr.params().scene_scale == 0.0f);  // auto, not yet known
  CHECK(tr.snapshot().size() == 0);
  CHECK(tr.graph().size() == 0);
  const std::vector<glm::vec2> pixel = {{80, 60}};
  CHECK(tr.bind(pixel, 0.01f) == std::vector<std::int64_t>{-1});
  float median = 0;
  for (std::uint32_t k = 0; k < 4; ++k) {
    auto f = gen.render(k);
    if (k < 2) std::fill(f.depth_m.begin(), f.depth_m.end(), 0.0f);
    for (auto& z : f.depth_m) z *= 10.0f;
    if (k == 2) {
      std::vector<float> v;
      for (const float z : f.depth_m)
        if (z > 0) v.push_back(z);
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      median = v[v.size() / 2];
    }
    const auto r = tr.track({f.depth_m, f.rgb.pixels, {}, f.labels, f.probabilities, 4});
    INFO("frame " << k);
    CHECK(tr.frame_count() == k + 1);
    if (k < 2) {
      CHECK(r.status == tracker::FrameStatus::no_valid_pixels);
      CHECK(tr.params().scene_scale == 0.0f);
    } else {
      CHECK(r.status ==
            (k == 2 ? tracker::FrameStatus::initialised : tracker::FrameStatus::tracked));
      CHECK(tr.params().scene_scale == Approx(tracker::auto_scene_scale(median)));
      CHECK(tr.params().scene_scale > 5.0f);
      CHECK(tr.params().max_depth_m == Approx(params.max_depth_m * tr.params().scene_scale));
    }
  }
  CHECK(tr.snapshot().size() > 0);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: stale surfels are deleted on the device and the counts and ids agree",
          "[tracker][e2e]") {
  // Every surfel a frame does not merge into is deleted at once (no grace, no confidence is
  // stable): fusion_compact's deletion and append paths run on every frame.
  auto p = synth::preset("tiny");
  p.frames = 5;
  tracker::TrackerParams params;
  params.fusion.unseen_frames_before_delete = 0;
  params.fusion.stable_confidence = 1e9;
  auto& ctx = test::gpu();
  const synth::SceneGenerator gen(p);
  tracker::Tracker tr(ctx, test::intrinsics_of(gen.camera()), params);
  std::size_t deleted = 0;
  std::vector<std::int64_t> bound;
  for (std::uint32_t k = 0; k < p.frames; ++k) {
    const auto f = gen.render(k);
    std::vector<std::uint8_t> excluded(f.labels.size());
    for (std::size_t i = 0; i < excluded.size(); ++i) excluded[i] = f.labels[i] == synth::kTool;
    const auto before = k ? tr.snapshot().size() : 0;
    const auto r = tr.track({f.depth_m, f.rgb.pixels, excluded, f.labels, f.probabilities, 4});
    if (k == 0) {
      std::vector<glm::vec2> at;
      for (const auto& t : f.track_points) at.emplace_back(t.x, t.y);
      bound = tr.bind(at, 0.01f * tr.params().scene_scale);
      continue;
    }
    CHECK(r.status == tracker::FrameStatus::tracked);
    deleted += r.surfels_deleted;
    CHECK(r.surfels == before + r.surfels_added - r.surfels_deleted);
    CHECK(tr.snapshot().size() == r.surfels);
  }
  CHECK(deleted > 0);
  // Bound surfels either project or are reported deleted; some survive (they are seen).
  const auto now = tr.project(bound);
  CHECK(std::count_if(now.begin(), now.end(), [](const auto& q) { return q.has_value(); }) > 0);
  REQUIRE_NO_VALIDATION_MESSAGES();
}

TEST_CASE("tracker: a frame whose cost is not finite is non_finite, not tracked",
          "[tracker][e2e]") {
  // NaN class probabilities given to the library in frame 1 (the readers and the Python module
  // refuse them, a caller of the library may not) are fused into the model's scores, and the
  // cost of the frames after it is NaN: every step is rejected and the model stands still. Such
  // a frame is reported non_finite, not tracked.
  auto p = synth::preset("tiny");
  p.frames = 4;
  const synth::SceneGenerator gen(p);
  tracker::Tracker tr(test::gpu(), test::intrinsics_of(gen.camera()),
                      tracker::method_preset("semantic-super"));
  std::size_t not_finite = 0;
  for (std::uint32_t k = 0; k < p.frames; ++k) {
    auto f = gen.render(k);
    if (k == 1) std::fill(f.probabilities.begin(), f.probabilities.end(), std::nanf(""));
    std::vector<std::uint8_t> excluded(f.labels.size());
    for (std::size_t i = 0; i < excluded.size(); ++i) excluded[i] = f.labels[i] == synth::kTool;
    const auto r = tr.track({f.depth_m, f.rgb.pixels, excluded, f.labels, f.probabilities, 4});
    if (k == 0 || (std::isfinite(r.cost_before) && std::isfinite(r.cost_after))) continue;
    CAPTURE(k, r.cost_before, r.cost_after);
    CHECK(r.status == tracker::FrameStatus::non_finite);
    ++not_finite;
  }
  CHECK(not_finite > 0);
  REQUIRE_NO_VALIDATION_MESSAGES();
}
