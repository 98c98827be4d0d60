// A test scene with one large jump (docs/flow.md "Large motion"): frame 0 of the synthetic `lab`
// scene at 640x480 with its texture's contrast cut to a third and extra image noise (weak,
// noisy texture), and frame 1 the same scene carried by a smooth non-rigid field of 100-120 px
// (depth and labels carried with it, new image and depth noise), as a grasper yanking tissue or
// the endoscope jumping. Ground truth: where each of frame 0's track points went.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "semsuper/synth/synth.h"

namespace semsuper::test {

struct JumpFrame {
  std::vector<float> rgb;  // 3 channels, 0-1
  std::vector<float> depth_m;
  std::vector<std::uint8_t> labels, excluded;  // excluded: the tool, and pixels from outside
};

struct JumpScene {
  io::CameraInfo camera;
  JumpFrame frames[2];
  std::vector<float> x0, y0;        // frame 0's track points (all visible there)
  std::vector<float> x1, y1;        // where they are in frame 1
  std::vector<std::uint8_t> seen1;  // inside frame 1 (a margin of 8 px), on tissue
  double mean_motion_px = 0;        // over the points seen in frame 1
};

namespace jump_detail {

// The field that carries frame 0 into frame 1, as a backward map: frame 1 at q shows frame 0 at
// q - g(q). Mostly to the right and down, stretching across the image.
inline void field(float x, float y, float w, float h, float amplitude_px, float& gx, float& gy) {
  constexpr float kPi = 3.14159265f;
  gx = amplitude_px * (0.80f + 0.25f * std::sin(2 * kPi * y / (1.3f * h) + 0.5f));
  gy = amplitude_px * (0.45f + 0.20f * std::cos(2 * kPi * x / (1.1f * w)));
}

}  // namespace jump_detail

/// `amplitude_px` 120: points move 100-120 px (mean about 107); `seed` draws the scene's noise.
inline JumpScene make_jump_scene(float amplitude_px = 120.0f, std::uint32_t seed = 1,
                                 float contrast = 1.0f / 3.0f, float image_noise = 0.02f) {
  auto p = synth::preset("lab");
  p.frames = 1;
  p.seed = seed;
  const synth::SceneGenerator gen(p);
  const auto f0 = gen.render(0);
  JumpScene s;
  s.camera = gen.camera();
  const int W = static_cast<int>(p.width), H = static_cast<int>(p.height);
  const std::size_t n = std::size_t(W) * H;
  std::mt19937 rng(seed * 977u + 13u);
  std::normal_distribution<float> gauss(0.0f, 1.0f);

  // Frame 0: the texture's contrast cut around each channel's mean, plus noise.
  float mean[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) mean[c] += f0.rgb.pixels[3 * i + c] / static_cast<float>(n);
  std::vector<float> weak(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c)
      weak[3 * i + c] = mean[c] + contrast * (f0.rgb.pixels[3 * i + c] - mean[c]);
  auto noisy = [&](float v) { return std::clamp(v + image_noise * gauss(rng), 0.0f, 1.0f); };
  JumpFrame& a = s.frames[0];
  a.rgb.resize(3 * n);
  for (std::size_t i = 0; i < 3 * n; ++i) a.rgb[i] = noisy(weak[i]);
  a.depth_m = f0.depth_m;
  a.labels = f0.labels;
  a.excluded.resize(n);
  for (std::size_t i = 0; i < n; ++i) a.excluded[i] = f0.labels[i] == synth::kTool;

  // Frame 1: frame 0 (before its noise) carried by the field, bilinear colours, nearest depth
  // and labels; what comes from outside frame 0 has no depth and is excluded.
  JumpFrame& b = s.frames[1];
  b.rgb.assign(3 * n, 0.5f);
  b.depth_m.assign(n, 0.0f);
  b.labels.assign(n, synth::kBackground);
  b.excluded.assign(n, 1);
  const float depth_noise = p.depth_noise_m;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t o = std::size_t(y) * W + x;
      float gx, gy;
      jump_detail::field(float(x), float(y), float(W), float(H), amplitude_px, gx, gy);
      const float sx = float(x) - gx, sy = float(y) - gy;
      if (!(sx >= 0 && sy >= 0 && sx <= float(W - 1) && sy <= float(H - 1))) {
        for (int c = 0; c < 3; ++c) b.rgb[3 * o + c] = noisy(mean[c]);
        continue;
      }
      const int ix = std::min(int(sx), W - 2), iy = std::min(int(sy), H - 2);
      const float fx = sx - float(ix), fy = sy - float(iy);
      const std::size_t i00 = std::size_t(iy) * W + ix;
      for (int c = 0; c < 3; ++c) {
        const auto at = [&](std::size_t i) { return weak[3 * i + c]; };
        const float v = (1 - fy) * ((1 - fx) * at(i00) + fx * at(i00 + 1)) +
                        fy * ((1 - fx) * at(i00 + W) + fx * at(i00 + W + 1));
        b.rgb[3 * o + c] = noisy(v);
      }
      const std::size_t i = std::size_t(std::lround(sy)) * W + std::size_t(std::lround(sx));
      const float z = f0.clean_depth_m[i];
      const float zs = z / 0.1f;
      b.depth_m[o] =
          f0.depth_m[i] > 0 ? std::max(0.0f, z + depth_noise * zs * zs * gauss(rng)) : 0.0f;
      b.labels[o] = f0.labels[i];
      b.excluded[o] = f0.labels[i] == synth::kTool;
    }

  // Ground truth: p goes to q with q - g(q) = p (fixed point; the field is smooth and slow).
  double sum = 0;
  std::size_t seen = 0;
  for (const auto& t : f0.track_points) {
    float qx = t.x, qy = t.y;
    for (int k = 0; k < 50; ++k) {
      float gx, gy;
      jump_detail::field(qx, qy, float(W), float(H), amplitude_px, gx, gy);
      qx = t.x + gx;
      qy = t.y + gy;
    }
    s.x0.push_back(t.x);
    s.y0.push_back(t.y);
    s.x1.push_back(qx);
    s.y1.push_back(qy);
    const bool inside = qx >= 8 && qy >= 8 && qx <= float(W - 9) && qy <= float(H - 9);
    const bool tissue =
        inside &&
        b.labels[std::size_t(std::lround(qy)) * W + std::size_t(std::lround(qx))] != synth::kTool;
    s.seen1.push_back(tissue ? 1 : 0);
    if (tissue) {
      sum += std::hypot(qx - t.x, qy - t.y);
      ++seen;
    }
  }
  s.mean_motion_px = seen ? sum / double(seen) : 0;
  return s;
}

}  // namespace semsuper::test
