// The tracker applies the tool exclusion itself (Tracker::exclude_classes): excluding the tool
// class by its role gives bit for bit what a caller's exclusion map of the same pixels gives;
// the map is the union of the caller's pixels and the classes; exclude_tool off and
// FrameInput::class_exclusion off leave the classes as tissue.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "gpu_test_support.h"
#include "semsuper/synth/synth.h"
#include "semsuper/tracker/tracker.h"

using namespace semsuper;

namespace {

enum class Way { caller_map, by_class, by_class_off, class_exclusion_off };

struct Run {
  std::vector<tracker::SurfelArrays> models;
  std::vector<std::vector<std::uint8_t>> excluded;
};

Run track(Way way, std::uint32_t frames = 3) {
  auto sp = synth::preset("tiny");
  sp.frames = frames;
  const synth::SceneGenerator gen(sp);
  tracker::TrackerParams params;
  if (way == Way::by_class_off) params.exclude_tool = false;
  tracker::Tracker tr(test::gpu(), test::intrinsics_of(gen.camera()), params);
  std::vector<bool> tool(4, false);
  tool[synth::kTool] = true;
  if (way != Way::caller_map) tr.exclude_classes(tool);
  Run out;
  for (std::uint32_t k = 0; k < frames; ++k) {
    const auto f = gen.render(k);
    std::vector<std::uint8_t> map;
    if (way == Way::caller_map) {
      map.resize(f.labels.size());
      for (std::size_t i = 0; i < map.size(); ++i) map[i] = f.labels[i] == synth::kTool;
    }
    tracker::FrameInput in{f.depth_m, f.rgb.pixels, map, f.labels, f.probabilities, 4};
    if (way == Way::class_exclusion_off) in.class_exclusion = false;
    tr.track(in);
    out.models.push_back(tr.snapshot());
    out.excluded.emplace_back(tr.excluded().begin(), tr.excluded().end());
  }
  return out;
}

std::size_t count(const std::vector<std::uint8_t>& v) {
  return static_cast<std::size_t>(std::count(v.begin(), v.end(), std::uint8_t{1}));
}

}  // namespace

TEST_CASE("the tracker excludes tool-role classes as a caller's map of them would", "[tracker]") {
  const auto map = track(Way::caller_map);
  const auto classes = track(Way::by_class);
  REQUIRE(map.models.size() == classes.models.size());
  for (std::size_t k = 0; k < map.models.size(); ++k) {
    REQUIRE(map.excluded[k] == classes.excluded[k]);
    REQUIRE(count(classes.excluded[k]) > 100);  // the tool is in view
    const auto& a = map.models[k];
    const auto& b = classes.models[k];
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      REQUIRE(a.positions[i].x == b.positions[i].x);
      REQUIRE(a.positions[i].y == b.positions[i].y);
      REQUIRE(a.positions[i].z == b.positions[i].z);
    }
  }
}

TEST_CASE("without exclude_tool or with class_exclusion off the tool class is tissue",
          "[tracker]") {
  const auto on = track(Way::by_class, 1);
  for (const auto way : {Way::by_class_off, Way::class_exclusion_off}) {
    const auto off = track(way, 1);
    REQUIRE(count(off.excluded[0]) == 0);
    // Tool pixels with depth become surfels of the first frame.
    REQUIRE(off.models[0].size() > on.models[0].size() + 100);
  }
}
