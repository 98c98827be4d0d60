// Labels without probabilities are one-hot scores of class_count classes (FrameInput): tracking
// the tiny scene with its labels alone gives bit for bit what one-hot probabilities of the same
// labels give, and tracks (the Python binding once handed labels-only frames a garbage score
// span, which initialised half the surfels and made every later frame non_finite).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "gpu_test_support.h"
#include "semsuper/synth/synth.h"
#include "semsuper/tracker/tracker.h"

using namespace semsuper;

namespace {

struct Run {
  std::vector<tracker::FrameResult> results;
  std::vector<tracker::SurfelArrays> models;
};

Run track(bool one_hot, std::uint32_t frames = 3) {
  auto sp = synth::preset("tiny");
  sp.frames = frames;
  const synth::SceneGenerator gen(sp);
  tracker::Tracker tr(test::gpu(), test::intrinsics_of(gen.camera()), tracker::TrackerParams{});
  constexpr std::uint32_t C = 4;
  Run out;
  for (std::uint32_t k = 0; k < frames; ++k) {
    const auto f = gen.render(k);
    const std::size_t n = f.labels.size();
    std::vector<float> probs;
    if (one_hot) {
      probs.assign(C * n, 0.0f);
      for (std::size_t i = 0; i < n; ++i) probs[f.labels[i] * n + i] = 1.0f;
    }
    const tracker::FrameInput in{f.depth_m, f.rgb.pixels, {}, f.labels, probs, C};
    out.results.push_back(tr.track(in));
    out.models.push_back(tr.snapshot());
  }
  return out;
}

template <class V>
bool same_bits(const std::vector<V>& a, const std::vector<V>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(V)) == 0);
}

}  // namespace

TEST_CASE("labels without probabilities track as one-hot probabilities, bit for bit", "[tracker]") {
  const auto labels = track(false);
  const auto one_hot = track(true);
  REQUIRE(labels.results.size() == one_hot.results.size());
  for (std::size_t k = 0; k < labels.results.size(); ++k) {
    INFO("frame " << k);
    const auto& a = labels.results[k];
    const auto& b = one_hot.results[k];
    CHECK(a.status == (k == 0 ? tracker::FrameStatus::initialised : tracker::FrameStatus::tracked));
    CHECK(a.status == b.status);
    CHECK(a.surfels == b.surfels);
    CHECK(a.correspondences == b.correspondences);
    CHECK(a.lm_iterations == b.lm_iterations);
    CHECK(std::isfinite(a.cost_after));
    CHECK(std::memcmp(&a.cost_after, &b.cost_after, sizeof(double)) == 0);
    const auto& ma = labels.models[k];
    const auto& mb = one_hot.models[k];
    REQUIRE(ma.size() > 10000);  // the whole first frame's tissue, not a part of it
    CHECK(ma.class_groups == 1);
    CHECK(same_bits(ma.positions, mb.positions));
    CHECK(same_bits(ma.normals, mb.normals));
    CHECK(same_bits(ma.colours, mb.colours));
    CHECK(same_bits(ma.scores, mb.scores));
  }
}
