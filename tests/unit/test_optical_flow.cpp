// The flow map of optical_flow.h: a known shift is found, excluded (tool) pixels and
// inconsistent flow give no target, a blank image is reported.
#include <catch2/catch.hpp>

#include <cmath>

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

TEST_CASE("optical flow: a blank image is reported, not trusted", "[flow]") {
  const auto a = texture(0);
  const std::vector<float> blank(a.size(), 0.5f), depth(a.size(), 0.1f);
  const auto m = compute_flow_map(a, blank, kW, kH, depth, {}, {}, FlowParams{});
  CHECK(m.problem.find("blank") != std::string::npos);
  CHECK(m.valid == 0);
}
