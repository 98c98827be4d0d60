// The flow map of optical_flow.h: a known shift is found, excluded (tool) pixels and
// inconsistent flow give no target, a blank image is reported.
#include <catch2/catch.hpp>

#include <cmath>
#include <tuple>
#include <utility>

#include "semsuper/tracker/optical_flow.h"

using namespace semsuper::tracker;

namespace {
constexpr std::uint32_t kW = 128, kH = 96;
std::vector<float> texture(float shift_px) {
  std::vector<float> g(std::size_t{kW} * kH);
  for (std::size_t i = 0; i < g.size(); ++i) {
    const float x = static_cast<float>(i % kW) - shift_px, y = static_cast<float>(i / kW);
    g[i] = 0.5f + 0.18f * std::sin(0.37f * x + 0.11f * y) +
           0.15f * std::cos(0.23f * y - 0.29f * x) +
           0.1f * std::sin(0.71f * x) * std::cos(0.53f * y);
  }
  return g;
}
}  // namespace

TEST_CASE("optical flow: a 3 px shift is found; tool pixels give no target", "[flow]") {
  const auto a = texture(0), b = texture(3.0f);
  const std::vector<float> depth(a.size(), 0.1f);
  std::vector<std::uint8_t> tool(a.size(), 0);
  for (std::size_t i = 0; i < tool.size(); ++i) tool[i] = (i % kW) >= 90 && (i % kW) < 110;
  for (auto method : {FlowParams::Method::dis, FlowParams::Method::farneback}) {
    FlowParams p;
    p.method = method;
    const auto m = compute_flow_map(a, b, kW, kH, depth, tool, tool, p);
    REQUIRE(m.problem.empty());
    double err = 0;
    std::size_t n = 0, on_tool = 0;
    for (std::size_t i = 0; i < m.texels.size(); ++i) {
      if (m.texels[i].w < 0.5f) continue;
      const auto x = static_cast<std::uint32_t>(i % kW), y = static_cast<std::uint32_t>(i / kW);
      on_tool += tool[i];
      if (x < 10 || y < 10 || x >= 80 || y >= kH - 10) continue;  // inside, away from the tool
      err += std::hypot(m.texels[i].x - 3.0, m.texels[i].y);
      ++n;
    }
    CHECK(on_tool == 0);
    REQUIRE(n > 2000);
    CHECK(err / static_cast<double>(n) < 0.3);
    CHECK(m.valid < m.texels.size() * 9 / 10);  // the tool band and the border go
  }
}

TEST_CASE("optical flow: an estimator kept between frames gives what a fresh one gives", "[flow]") {
  // The tracker keeps one OpticalFlow (its DIS buffers) for the whole run: a call must not
  // depend on the calls before it, in either direction or at another image size.
  const auto a = texture(0), b = texture(3.0f), c = texture(-2.0f);
  const std::vector<float> depth(a.size(), 0.1f);
  OpticalFlow kept{FlowParams{}};
  (void)kept.compute(c, a, kW, kH, depth, {}, {});
  const std::vector<float> small(64 * 48, 0.5f), small_depth(64 * 48, 0.1f);
  std::vector<float> small_b(small.size());
  for (std::size_t i = 0; i < small.size(); ++i) small_b[i] = a[(i / 64) * kW + i % 64];
  (void)kept.compute(small_b, small_b, 64, 48, small_depth, {}, {});
  const auto again = kept.compute(a, b, kW, kH, depth, {}, {});
  const auto fresh = compute_flow_map(a, b, kW, kH, depth, {}, {}, FlowParams{});
  REQUIRE(again.texels.size() == fresh.texels.size());
  CHECK(again.valid == fresh.valid);
  CHECK(again.valid > a.size() / 2);
  std::size_t same = 0;
  for (std::size_t i = 0; i < fresh.texels.size(); ++i) same += again.texels[i] == fresh.texels[i];
  CHECK(same == fresh.texels.size());
}

namespace {
// A smooth w x h texture and the same texture moved `shift` px to the right.
std::pair<std::vector<float>, std::vector<float>> shifted_pair(std::uint32_t w, std::uint32_t h,
                                                               float shift) {
  std::vector<float> a(std::size_t{w} * h), b(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const float x = static_cast<float>(i % w), y = static_cast<float>(i / w);
    auto t = [&](float s) {
      return 0.5f + 0.18f * std::sin(0.11f * (x - s) + 0.07f * y) +
             0.15f * std::cos(0.09f * y - 0.13f * (x - s));
    };
    a[i] = t(0.0f);
    b[i] = t(shift);
  }
  return {a, b};
}
}  // namespace

TEST_CASE("optical flow: DIS matches down to the pyramid level nearest 320 px wide", "[flow]") {
  // flow.finest_scale -1: level 1 at 640 px, 2 at 1280 px (the default was measured at 640).
  for (auto [w, h, level] : {std::tuple{640u, 480u, 1}, std::tuple{1280u, 960u, 2}}) {
    const auto [a, b] = shifted_pair(w, h, 5.0f);
    const std::vector<float> depth(a.size(), 0.1f);
    FlowParams automatic, fixed, finer;
    fixed.finest_scale = level;
    finer.finest_scale = level - 1;
    const auto m = compute_flow_map(a, b, w, h, depth, {}, {}, automatic);
    const auto f = compute_flow_map(a, b, w, h, depth, {}, {}, fixed);
    const auto g = compute_flow_map(a, b, w, h, depth, {}, {}, finer);
    CAPTURE(w, level);
    REQUIRE(m.texels.size() == f.texels.size());
    CHECK(m.texels == f.texels);
    CHECK(m.texels != g.texels);
  }
}

TEST_CASE("optical flow: the DIS refinement and stride settings reach the estimator", "[flow]") {
  // -1 / 0 are the preset's own (fast: 5 refinement iterations, stride 4), so they give the
  // preset's flow; other values give another flow that still finds the shift.
  const std::uint32_t w = 320, h = 240;
  const auto [a, b] = shifted_pair(w, h, 3.0f);
  const std::vector<float> depth(a.size(), 0.1f);
  FlowParams preset, own, no_refinement, stride;
  own.refine_iterations = 5;
  own.patch_stride = 4;
  no_refinement.refine_iterations = 0;
  stride.patch_stride = 6;
  const auto p = compute_flow_map(a, b, w, h, depth, {}, {}, preset);
  CHECK(compute_flow_map(a, b, w, h, depth, {}, {}, own).texels == p.texels);
  for (const FlowParams& q : {no_refinement, stride}) {
    const auto m = compute_flow_map(a, b, w, h, depth, {}, {}, q);
    CHECK(m.texels != p.texels);
    const glm::vec4 centre = m.texels[std::size_t{h / 2} * w + w / 2];
    CHECK(std::abs(centre.x - 3.0f) < 0.5f);
    CHECK(std::abs(centre.y) < 0.5f);
  }
  TrackerParams bad;
  bad.flow.refine_iterations = -2;
  CHECK(bad.validate().find("flow.refine_iterations") != std::string::npos);
  bad = TrackerParams{};
  bad.flow.patch_stride = 100;
  CHECK(bad.validate().find("flow.patch_stride") != std::string::npos);
}

TEST_CASE("optical flow: a blank image is reported, not trusted", "[flow]") {
  const auto a = texture(0);
  const std::vector<float> blank(a.size(), 0.5f), depth(a.size(), 0.1f);
  const auto m = compute_flow_map(a, blank, kW, kH, depth, {}, {}, FlowParams{});
  CHECK(m.problem.find("blank") != std::string::npos);
  CHECK(m.valid == 0);
}

namespace {
// A static textured sheet (class 2) under a band (class 1, x in [100, 150)) whose own texture
// slides `slide_px` down along it: the band's edges do not move, only what is inside it.
float noise(float x, float y, std::uint32_t seed) {
  auto hash = [&](int i, int j) {
    std::uint32_t h = static_cast<std::uint32_t>(i) * 0x8da6b343u ^
                      static_cast<std::uint32_t>(j) * 0xd8163841u ^ seed * 0xcb1ab31fu;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    return static_cast<float>((h ^ (h >> 15)) & 0xffffu) / 65535.0f;
  };
  const int i = static_cast<int>(std::floor(x)), j = static_cast<int>(std::floor(y));
  const float tx = x - static_cast<float>(i), ty = y - static_cast<float>(j);
  const float a = hash(i, j) + (hash(i + 1, j) - hash(i, j)) * tx;
  const float b = hash(i, j + 1) + (hash(i + 1, j + 1) - hash(i, j + 1)) * tx;
  return a + (b - a) * ty;
}
constexpr std::uint32_t kBandW = 320, kBandH = 240;
std::vector<float> band_scene(float slide_px, std::vector<std::uint8_t>* labels) {
  std::vector<float> g(std::size_t{kBandW} * kBandH);
  if (labels) labels->assign(g.size(), 2);
  for (std::uint32_t y = 0; y < kBandH; ++y)
    for (std::uint32_t x = 0; x < kBandW; ++x) {
      const float fx = static_cast<float>(x), fy = static_cast<float>(y);
      const bool band = x >= 100 && x < 150;
      const float v =
          band ? 0.6f * noise(fx / 9, (fy - slide_px) / 9, 3) +
                     0.3f * noise(fx / 3, (fy - slide_px) / 3, 4)
               : 0.2f + 0.5f * noise(fx / 7, fy / 7, 1) + 0.2f * noise(fx / 2, fy / 2, 2);
      g[std::size_t{y} * kBandW + x] = v;
      if (labels && band) (*labels)[std::size_t{y} * kBandW + x] = 1;
    }
  return g;
}
// Mean flow error inside the band (true flow (0, slide)) and on the sheet (0, 0), over pixels
// with a consistent flow, away from the borders and the band's edges.
std::pair<double, double> band_errors(const FlowMap& m, float slide_px) {
  double band = 0, sheet = 0;
  std::size_t nb = 0, ns = 0;
  for (std::uint32_t y = 20; y + 20 + static_cast<std::uint32_t>(slide_px) < kBandH; ++y)
    for (std::uint32_t x = 20; x + 20 < kBandW; ++x) {
      const auto& t = m.texels[std::size_t{y} * kBandW + x];
      if (t.w < 0.5f) continue;
      if (x >= 108 && x < 142) {
        band += std::hypot(t.x, t.y - slide_px);
        ++nb;
      } else if (x < 90 || x >= 160) {
        sheet += std::hypot(t.x, t.y);
        ++ns;
      }
    }
  return {nb ? band / static_cast<double>(nb) : 1e9, ns ? sheet / static_cast<double>(ns) : 1e9};
}
}  // namespace

TEST_CASE("optical flow: a band sliding 40 px along itself is found only with the class shift",
          "[flow]") {
  std::vector<std::uint8_t> la, lb;
  const auto a = band_scene(0, &la), b = band_scene(40, &lb);
  const std::vector<float> depth(a.size(), 1.0f);
  FlowParams off;
  off.class_shift_px = 0;
  const auto plain = compute_flow_map(a, b, kBandW, kBandH, depth, {}, {}, off, la, lb);
  CHECK(plain.shifts.empty());
  const auto [plain_band, plain_sheet] = band_errors(plain, 40);
  CHECK(plain_band > 10.0);  // coarse-to-fine flow does not see it

  const auto seeded = compute_flow_map(a, b, kBandW, kBandH, depth, {}, {}, FlowParams{}, la, lb);
  REQUIRE(seeded.shifts.size() == 1);  // the band; the sheet did not move
  CHECK(seeded.shifts[0].label == 1);
  CHECK(std::abs(seeded.shifts[0].dx) < 2.0f);
  CHECK(std::abs(seeded.shifts[0].dy - 40.0f) < 2.0f);
  const auto [band, sheet] = band_errors(seeded, 40);
  CHECK(band < 1.0);
  CHECK(sheet < 0.5);
  INFO("plain: band " << plain_band << " sheet " << plain_sheet);
  CHECK(sheet <= plain_sheet + 0.2);
}
