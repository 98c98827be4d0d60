// Large motion with the default parameters (docs/flow.md "Large motion"): the tissue of a
// weakly textured, noisy scene jumps 100-120 px between two frames (tests/support/jump_scene.h);
// semantic-super, as `semsuper track` runs it, follows it to within a tenth of standing still
// (three draws' mean), with and without a segmentation.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "gpu_test_support.h"
#include "jump_scene.h"
#include "semsuper/tracker/tracker.h"

using namespace semsuper;

namespace {

struct JumpOutcome {
  double error = 0, no_motion = 0;  // mean px over the points seen in frame 1
  std::size_t points = 0;
  tracker::FrameResult jump;  // frame 1's result
};

JumpOutcome track_jump(const test::JumpScene& s, const tracker::TrackerParams& params,
                       bool segmentation) {
  tracker::Tracker tr(test::gpu(), test::intrinsics_of(s.camera), params);
  auto input = [&](const test::JumpFrame& f) {
    tracker::FrameInput in{f.depth_m, f.rgb, f.excluded};
    if (segmentation) {
      in.labels = f.labels;
      in.class_count = 4;
    }
    return in;
  };
  const auto first = tr.track(input(s.frames[0]));
  REQUIRE(first.status == tracker::FrameStatus::initialised);
  std::vector<glm::vec2> at0;
  for (std::size_t p = 0; p < s.x0.size(); ++p) at0.emplace_back(s.x0[p], s.y0[p]);
  const auto ids = tr.bind(at0, 0.01f * tr.params().scene_scale);
  const auto bound = tr.project(ids);
  JumpOutcome out;
  out.jump = tr.track(input(s.frames[1]));
  const auto now = tr.project(ids);
  for (std::size_t p = 0; p < ids.size(); ++p) {
    if (!s.seen1[p]) continue;
    const glm::vec2 offset = bound[p] ? at0[p] - *bound[p] : glm::vec2(0);
    const glm::vec2 pred = now[p] ? *now[p] + offset : at0[p];
    out.error += std::hypot(double(pred.x - s.x1[p]), double(pred.y - s.y1[p]));
    out.no_motion += std::hypot(double(at0[p].x - s.x1[p]), double(at0[p].y - s.y1[p]));
    ++out.points;
  }
  REQUIRE(out.points > 20);
  out.error /= double(out.points);
  out.no_motion /= double(out.points);
  return out;
}

}  // namespace

TEST_CASE("tracker: a 100+ px jump on weak texture is followed with the default parameters",
          "[tracker][flow][e2e]") {
  const auto params = tracker::method_preset("semantic-super");  // what `track` runs
  // Three draws of the scene: their mean within a tenth of standing still, each within 15 %.
  for (const bool segmentation : {false, true}) {
    double mean_ratio = 0;
    for (std::uint32_t seed = 1; seed <= 3; ++seed) {
      const auto scene = test::make_jump_scene(120.0f, seed);
      REQUIRE(scene.mean_motion_px > 100);
      const auto r = track_jump(scene, params, segmentation);
      std::printf(
          "jump scene, seed %u, %s segmentation: %.2f px against %.2f standing still "
          "(%.1f %%), flow %s\n",
          seed, segmentation ? "with" : "without", r.error, r.no_motion,
          100 * r.error / r.no_motion, r.jump.flow_used.c_str());
      INFO("seed " << seed << (segmentation ? " with" : " without") << " segmentation: error "
                   << r.error << " px, standing still " << r.no_motion << " px over " << r.points
                   << " points; flow " << r.jump.flow_used << ", fail share "
                   << r.jump.flow_fb_fail_share << " -> " << r.jump.flow_escalated_fail_share
                   << ", shift (" << r.jump.flow_global_shift_x << ", "
                   << r.jump.flow_global_shift_y << ") px");
      CHECK(r.jump.status == tracker::FrameStatus::tracked);
      CHECK(r.jump.flow_used == "escalated:global-shift");
      CHECK(r.jump.flow_fb_fail_share > params.flow.escalate_fail_share);
      CHECK(r.error <= 0.15 * r.no_motion);
      mean_ratio += r.error / r.no_motion / 3;
    }
    INFO((segmentation ? "with" : "without")
         << " segmentation: three-seed mean " << 100 * mean_ratio << " % of standing still");
    CHECK(mean_ratio <= 0.10);
  }
  REQUIRE_NO_VALIDATION_MESSAGES();
}
