// CPU references of class_boundaries.comp and jump_flood.comp, bit for bit, and the exact answer.
#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "semsuper/tracker/nearest_boundary.h"

namespace semsuper::tracker {

ClassSlots ClassSlots::all(std::uint32_t class_count) {
  if (class_count > kMaxClasses)
    throw std::invalid_argument("nearest boundary maps: more than 8 classes");
  ClassSlots s;
  for (std::uint32_t c = 0; c < class_count; ++c)
    s.packed = (s.packed & ~(0xfu << (4 * c))) | (c << (4 * c));
  s.groups = class_groups_for(class_count);
  return s;
}

ClassSlots ClassSlots::present(std::span<const std::uint32_t> labels, std::uint32_t class_count) {
  if (class_count > kMaxClasses)
    throw std::invalid_argument("nearest boundary maps: more than 8 classes");
  std::uint32_t seen = 0;  // bit c: class c labels a pixel
  for (const std::uint32_t l : labels)
    if (l < class_count) seen |= 1u << l;
  ClassSlots s;
  std::uint32_t next = 0;
  for (std::uint32_t c = 0; c < class_count; ++c)
    if (seen & (1u << c)) s.packed = (s.packed & ~(0xfu << (4 * c))) | (next++ << (4 * c));
  s.groups = class_groups_for(next);
  return s;
}

std::vector<glm::uvec4> class_boundaries_reference(std::span<const std::uint32_t> labels,
                                                   std::uint32_t width, std::uint32_t height,
                                                   std::uint32_t group, const ClassSlots& slots) {
  std::vector<glm::uvec4> seeds(std::size_t{width} * height, glm::uvec4(kNoSeed));
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; ++x) {
      const std::uint32_t c = labels[std::size_t{y} * width + x];
      const bool boundary = (x > 0 && labels[std::size_t{y} * width + x - 1] != c) ||
                            (x + 1 < width && labels[std::size_t{y} * width + x + 1] != c) ||
                            (y > 0 && labels[std::size_t{y - 1} * width + x] != c) ||
                            (y + 1 < height && labels[std::size_t{y + 1} * width + x] != c);
      const std::uint32_t slot = slots.slot(c);
      if (boundary && slot != ClassSlots::kAbsent && slot / 4 == group)
        seeds[std::size_t{y} * width + x][static_cast<int>(slot % 4)] = pack_pixel(x, y);
    }
  return seeds;
}

std::vector<glm::uvec4> jump_flood_pass_reference(std::span<const glm::uvec4> src,
                                                  std::uint32_t width, std::uint32_t height,
                                                  int step) {
  std::vector<glm::uvec4> dst(src.size());
  const int W = static_cast<int>(width), H = static_cast<int>(height);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      glm::uvec4 best(kNoSeed);
      glm::ivec4 best_d(std::numeric_limits<int>::max());
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          // Clamped to the image like the shader (an edge texel seen twice: only tie order).
          const int qx = std::clamp(x + step * dx, 0, W - 1),
                    qy = std::clamp(y + step * dy, 0, H - 1);
          const glm::uvec4 cand = src[static_cast<std::size_t>(qy) * width + qx];
          for (int c = 0; c < 4; ++c) {
            if (cand[c] == kNoSeed) continue;
            const glm::ivec2 e = unpack_pixel(cand[c]) - glm::ivec2(x, y);
            const int d = e.x * e.x + e.y * e.y;
            if (d < best_d[c]) {
              best_d[c] = d;
              best[c] = cand[c];
            }
          }
        }
      dst[static_cast<std::size_t>(y) * width + x] = best;
    }
  return dst;
}

std::vector<int> jump_flood_steps(std::uint32_t width, std::uint32_t height,
                                  std::uint32_t max_distance_px) {
  std::uint32_t n = 1;
  while (n < std::max(width, height) && (max_distance_px == 0 || n <= max_distance_px)) n *= 2;
  std::vector<int> steps{1};
  for (std::uint32_t k = n / 2; k >= 1; k /= 2) steps.push_back(static_cast<int>(k));
  return steps;
}

std::vector<glm::uvec4> nearest_boundary_reference(std::span<const std::uint32_t> labels,
                                                   std::uint32_t width, std::uint32_t height,
                                                   std::uint32_t group, const ClassSlots& slots,
                                                   std::uint32_t max_distance_px) {
  auto seeds = class_boundaries_reference(labels, width, height, group, slots);
  for (int step : jump_flood_steps(width, height, max_distance_px))
    seeds = jump_flood_pass_reference(seeds, width, height, step);
  return seeds;
}

std::vector<glm::uvec4> nearest_boundary_exact(std::span<const std::uint32_t> labels,
                                               std::uint32_t width, std::uint32_t height,
                                               std::uint32_t group, const ClassSlots& slots) {
  const auto seeds = class_boundaries_reference(labels, width, height, group, slots);
  std::array<std::vector<glm::ivec2>, 4> boundary;
  for (const auto& s : seeds)
    for (int c = 0; c < 4; ++c)
      if (s[c] != kNoSeed) boundary[static_cast<std::size_t>(c)].push_back(unpack_pixel(s[c]));
  std::vector<glm::uvec4> out(seeds.size(), glm::uvec4(kNoSeed));
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; ++x)
      for (int c = 0; c < 4; ++c) {
        int best_d = std::numeric_limits<int>::max();
        std::uint32_t best = kNoSeed;
        for (const auto& b : boundary[static_cast<std::size_t>(c)]) {
          const glm::ivec2 e = b - glm::ivec2(static_cast<int>(x), static_cast<int>(y));
          const int d = e.x * e.x + e.y * e.y;
          const std::uint32_t packed =
              pack_pixel(static_cast<std::uint32_t>(b.x), static_cast<std::uint32_t>(b.y));
          if (d < best_d || (d == best_d && packed < best)) {
            best_d = d;
            best = packed;
          }
        }
        out[std::size_t{y} * width + x][c] = best;
      }
  return out;
}

}  // namespace semsuper::tracker
