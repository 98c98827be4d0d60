// Large motion in the flow (docs/flow.md "Large motion"): a 100-120 px non-rigid jump on weak,
// noisy texture defeats the configured DIS flow; its forward-backward check fails on most
// pixels, and the flow seeded with the image's dominant shift finds the jump. Small motion does
// not escalate.
#include <catch2/catch.hpp>

#include <cmath>

#include "jump_scene.h"
#include "semsuper/tracker/optical_flow.h"

using namespace semsuper;
using tracker::FlowMap;
using tracker::FlowParams;

namespace {

std::vector<float> grey(const std::vector<float>& rgb) {
  std::vector<float> g(rgb.size() / 3);
  for (std::size_t i = 0; i < g.size(); ++i)
    g[i] = (rgb[3 * i] + rgb[3 * i + 1] + rgb[3 * i + 2]) / 3.0f;
  return g;
}

struct FlowError {
  double epe = 0;  // mean end-point error (px) over the consistent pixels
  std::size_t n = 0;
};

// Against the scene's field: pixel p goes to q with q - g(q) = p.
FlowError error_of(const FlowMap& m, std::uint32_t w, std::uint32_t h, float amplitude_px) {
  FlowError e;
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) {
      const auto& t = m.texels[std::size_t{y} * w + x];
      if (t.w < 0.5f) continue;
      float qx = float(x), qy = float(y);
      for (int k = 0; k < 50; ++k) {
        float gx, gy;
        test::jump_detail::field(qx, qy, float(w), float(h), amplitude_px, gx, gy);
        qx = float(x) + gx;
        qy = float(y) + gy;
      }
      e.epe += std::hypot(double(t.x) - (qx - float(x)), double(t.y) - (qy - float(y)));
      ++e.n;
    }
  if (e.n) e.epe /= double(e.n);
  return e;
}

FlowMap flow_of(const test::JumpScene& s, const FlowParams& p) {
  const auto& a = s.frames[0];
  const auto& b = s.frames[1];
  return tracker::compute_flow_map(grey(a.rgb), grey(b.rgb), s.camera.width, s.camera.height,
                                   a.depth_m, a.excluded, b.excluded, p);
}

FlowParams defaults(std::uint32_t width) {
  FlowParams p;
  p.finest_scale = tracker::finest_scale_for(p, width);
  return p;
}

}  // namespace

TEST_CASE("optical flow: a 100+ px jump on weak texture escalates to the dominant-shift seed",
          "[flow]") {
  const auto s = test::make_jump_scene(120.0f);
  const std::uint32_t w = s.camera.width, h = s.camera.height;
  REQUIRE(s.mean_motion_px > 100);
  auto off = defaults(w);
  off.escalate_fail_share = 1.0f;
  const auto plain = flow_of(s, off);
  const auto escalated = flow_of(s, defaults(w));
  const auto e_plain = error_of(plain, w, h, 120.0f), e_esc = error_of(escalated, w, h, 120.0f);
  INFO("plain: " << plain.used << ", fail share " << plain.fb_fail_share << ", " << e_plain.n
                 << " px consistent, error " << e_plain.epe << " px; escalated: " << escalated.used
                 << ", fail share " << escalated.escalated_fail_share << ", " << e_esc.n
                 << " px, error " << e_esc.epe << " px, shift (" << escalated.global_dx << ", "
                 << escalated.global_dy << "), " << escalated.escalation_ms << " ms");
  CHECK(plain.used == "fast");
  CHECK(plain.fb_fail_share > 0.5f);  // the configured flow does not see the jump
  CHECK(escalated.fb_fail_share == plain.fb_fail_share);
  CHECK(escalated.used == "escalated:global-shift");
  // Weak texture and the 20-25 % of the image that leaves it: a few tenths fail even so.
  CHECK(escalated.escalated_fail_share < 0.7f);
  CHECK(e_esc.n > 10 * e_plain.n);
  CHECK(e_esc.epe < 2.5);  // 76.9 px without (1.75 with; 0.39 at 6 px of motion)
  CHECK(std::hypot(escalated.global_dx, escalated.global_dy) > 80.0f);
}

TEST_CASE("optical flow: small motion does not escalate", "[flow]") {
  const auto s = test::make_jump_scene(6.0f);
  const std::uint32_t w = s.camera.width, h = s.camera.height;
  const auto m = flow_of(s, defaults(w));
  const auto e = error_of(m, w, h, 6.0f);
  INFO(m.used << ", fail share " << m.fb_fail_share << ", error " << e.epe << " px");
  CHECK(m.used == "fast");
  CHECK(m.fb_fail_share < 0.3f);  // 0.23 on this weak texture
  CHECK(m.escalation_ms == 0);
  CHECK(m.escalated_fail_share == 0);
  CHECK(e.epe < 1.0);
}
