// The run (pipeline::Run, run_tracking): reading the next frame while one is tracked changes
// nothing (prefetch on = off, bit for bit); a Run stepped by hand on a source without load()
// (the live node's way) gives run_tracking's tracks and scores.
#include <catch2/catch.hpp>

#include <cstring>

#include "gpu_test_support.h"
#include "semsuper/pipeline/run.h"
#include "semsuper/synth/frame_source.h"

using namespace semsuper;

namespace {

bool same_tracks(const io::Tracks& a, const io::Tracks& b) {
  if (a.frame_ids != b.frame_ids || a.entries.size() != b.entries.size()) return false;
  for (std::size_t i = 0; i < a.entries.size(); ++i) {
    const auto &p = a.entries[i], &q = b.entries[i];
    if (p.visible != q.visible || std::memcmp(&p.x, &q.x, sizeof p.x) != 0 ||
        std::memcmp(&p.y, &q.y, sizeof p.y) != 0)
      return false;
  }
  return true;
}

}  // namespace

TEST_CASE("run_tracking: prefetching the next frame changes nothing", "[pipeline]") {
  const auto source = synth::synth_source("tiny", true, 6, 0, 0, 3);
  const tracker::TrackerParams params = tracker::method_preset("semantic-super");
  pipeline::TrackingControl on, off;
  on.prefetch = true;
  off.prefetch = false;
  const auto a = pipeline::run_tracking(test::gpu(), source, params, {}, {}, on);
  const auto b = pipeline::run_tracking(test::gpu(), source, params, {}, {}, off);
  REQUIRE(a.end == pipeline::RunEnd::complete);
  REQUIRE(b.end == pipeline::RunEnd::complete);
  REQUIRE(a.frames.size() == 6);
  REQUIRE(b.frames.size() == 6);
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    INFO("frame " << i);
    CHECK(a.frames[i].cost_after == b.frames[i].cost_after);
    CHECK(a.frames[i].surfels == b.frames[i].surfels);
  }
  REQUIRE(a.predicted);
  REQUIRE(b.predicted);
  CHECK(same_tracks(*a.predicted, *b.predicted));
  CHECK(a.error.mean == b.error.mean);
  CHECK(a.error.count > 100);
}

TEST_CASE("Run stepped frame by frame (a live source) gives run_tracking's run", "[pipeline]") {
  const auto source = synth::synth_source("tiny", true, 5, 0, 0, 4);
  const tracker::TrackerParams params = tracker::method_preset("super");
  pipeline::TrackingControl off;
  off.prefetch = false;
  const auto whole = pipeline::run_tracking(test::gpu(), source, params, {}, {}, off);
  REQUIRE(whole.end == pipeline::RunEnd::complete);
  // The live node's source: what is known before the first frame, no load() and no count.
  io::FrameSource live;
  live.camera = source.camera;
  live.classes = source.classes;
  // Its ground truth arrives filled (the synthetic source fills it frame by frame).
  auto truth = *source.ground_truth;
  std::vector<io::Frame> frames;
  for (std::size_t i = 0; i < source.count; ++i) {
    frames.push_back(source.load(i));
    for (std::size_t p = 0; p < truth.point_count; ++p)
      truth.at(i, p) = (*source.synth_tracks)[i][p];
  }
  live.ground_truth = truth;
  pipeline::Run run(test::gpu(), live, params);
  std::size_t labelled = 0;
  for (const auto& f : frames) labelled += !run.step(f).truth.empty();
  CHECK(labelled == source.count);
  const auto stepped = run.finish();
  CHECK(stepped.frames_total == source.count);  // a live run counts the frames that came
  REQUIRE(stepped.predicted);
  CHECK(same_tracks(*stepped.predicted, *whole.predicted));
  CHECK(stepped.error.mean == whole.error.mean);
  CHECK(stepped.error.count == whole.error.count);
  REQUIRE(whole.error.count > 100);
}
