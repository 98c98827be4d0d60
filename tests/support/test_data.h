// Seeded test inputs shared by CPU and GPU tests.
#pragma once
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "semsuper/tracker/camera.h"

namespace semsuper::test {

inline tracker::CameraIntrinsics test_camera(std::uint32_t w, std::uint32_t h) {
  tracker::CameraIntrinsics c;
  c.width = w;
  c.height = h;
  c.fx = 500.0f + 0.37f * static_cast<float>(w);
  c.fy = 510.0f + 0.29f * static_cast<float>(h);
  c.cx = 0.5f * static_cast<float>(w) - 0.3f;
  c.cy = 0.5f * static_cast<float>(h) + 0.7f;
  return c;
}

/// Depth with every kind of bad value: NaN, +/-inf, 0, negatives, out of range, in range.
inline std::vector<float> random_depth_with_invalid(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> depth(0.005f, 0.4f);
  std::uniform_int_distribution<int> kind(0, 19);
  std::vector<float> d(n);
  for (auto& z : d) {
    switch (kind(rng)) {
      case 0:
        z = std::numeric_limits<float>::quiet_NaN();
        break;
      case 1:
        z = std::numeric_limits<float>::infinity();
        break;
      case 2:
        z = -std::numeric_limits<float>::infinity();
        break;
      case 3:
        z = 0.0f;
        break;
      case 4:
        z = -depth(rng);
        break;
      case 5:
        z = 5.0f + depth(rng);
        break;  // beyond the test range
      default:
        z = depth(rng);
    }
  }
  return d;
}

/// A smooth random surface z(u, v) (metres) with a few holes: normals are well defined.
inline std::vector<float> smooth_depth(std::uint32_t w, std::uint32_t h, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> a(-1.0f, 1.0f);
  const float tilt_x = 0.0002f * a(rng), tilt_y = 0.0002f * a(rng);
  const float amp = 0.01f * (1.0f + a(rng)), fu = 0.05f + 0.03f * a(rng),
              fv = 0.04f + 0.02f * a(rng);
  std::vector<float> d(std::size_t{w} * h);
  for (std::uint32_t v = 0; v < h; ++v)
    for (std::uint32_t u = 0; u < w; ++u) {
      const float fu_ = static_cast<float>(u), fv_ = static_cast<float>(v);
      d[std::size_t{v} * w + u] =
          0.1f + tilt_x * fu_ + tilt_y * fv_ + amp * std::sin(fu * fu_) * std::cos(fv * fv_);
    }
  std::uniform_int_distribution<std::size_t> pick(0, d.size() - 1);
  for (std::size_t k = 0; k < d.size() / 50; ++k) d[pick(rng)] = 0.0f;  // holes
  return d;
}

}  // namespace semsuper::test
