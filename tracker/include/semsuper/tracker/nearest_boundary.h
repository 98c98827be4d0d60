// Nearest boundary pixels (class_boundaries + jump_flood, 1+JFA): per pixel, the nearest
// boundary pixel of each class region, for the morphing loss.
#pragma once
#include <glm/vec4.hpp>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker {

/// "No boundary pixel of this class" in the nearest-boundary maps.
inline constexpr std::uint32_t kNoSeed = 0xffffffffu;

/// Packs pixel (x, y) as x | y << 16 (images up to 65535 x 65534).
constexpr std::uint32_t pack_pixel(std::uint32_t x, std::uint32_t y) {
  return x | (y << 16);
}
inline glm::ivec2 unpack_pixel(std::uint32_t s) {
  return {static_cast<int>(s & 0xffffu), static_cast<int>(s >> 16)};
}

// --- nearest boundary pixels (class_boundaries + jump_flood) ----------------------------------

/// Which classes the maps hold and where: class c (0..7) in slot s = slot(c), channel s % 4 of
/// image s / 4, or absent (no map: read as kNoSeed everywhere). Packed one nibble a class
/// (0xf: absent) so that the kernels get it as one push constant.
struct ClassSlots {
  static constexpr std::uint32_t kAbsent = 0xfu;
  std::uint32_t packed = 0xffffffffu;
  std::uint32_t groups = 0;  ///< images used: ceil(classes held / 4)

  /// Classes 0 .. class_count - 1 in slots 0 .. class_count - 1 (class c in image c / 4).
  static ClassSlots all(std::uint32_t class_count);
  /// Only the classes of 0 .. class_count - 1 that label some pixel, in ascending order: a
  /// class without pixels has no boundary pixel, so its map would be kNoSeed everywhere.
  static ClassSlots present(std::span<const std::uint32_t> labels, std::uint32_t class_count);
  std::uint32_t slot(std::uint32_t c) const { return c < 8 ? (packed >> (4 * c)) & 0xfu : kAbsent; }
};

/// Seeds for the classes of image `group` (slots 4 group .. 4 group + 3, one channel each): a
/// pixel of such a class with a 4-neighbour inside the image of another class holds its own
/// packed position, else kNoSeed. (class_boundaries.comp also runs the first 1-step pass of
/// the flood on them: jump_flood_pass_reference(seeds, 1).)
std::vector<glm::uvec4> class_boundaries_reference(std::span<const std::uint32_t> labels,
                                                   std::uint32_t width, std::uint32_t height,
                                                   std::uint32_t group, const ClassSlots& slots);
/// One jump-flood pass (mirrors jump_flood.comp exactly, ties included).
std::vector<glm::uvec4> jump_flood_pass_reference(std::span<const glm::uvec4> seeds,
                                                  std::uint32_t width, std::uint32_t height,
                                                  int step);
/// The 1+JFA step sequence: 1, then N/2, N/4, ..., 1 with N the power of two >= max(W, H).
/// With max_distance_px > 0, N is only the power of two > max_distance_px: boundary pixels up
/// to that far (Chebyshev) are found, farther ones may not be (fewer passes).
std::vector<int> jump_flood_steps(std::uint32_t width, std::uint32_t height,
                                  std::uint32_t max_distance_px = 0);
/// Seeds, then every pass: what NearestBoundaryKernel computes, bit for bit.
std::vector<glm::uvec4> nearest_boundary_reference(std::span<const std::uint32_t> labels,
                                                   std::uint32_t width, std::uint32_t height,
                                                   std::uint32_t group, const ClassSlots& slots,
                                                   std::uint32_t max_distance_px = 0);
/// The exact answer by brute force (nearest boundary pixel, lowest packed value on ties), for
/// measuring how far the jump flood is from it.
std::vector<glm::uvec4> nearest_boundary_exact(std::span<const std::uint32_t> labels,
                                               std::uint32_t width, std::uint32_t height,
                                               std::uint32_t group, const ClassSlots& slots);

/// Once per frame: the nearest boundary pixel of every class held (ClassSlots) at every pixel,
/// as packed positions in rgba32ui images (image g holds slots 4g .. 4g + 3). All four classes
/// of an image flood together, so 4 classes cost one set of passes (storage images:
/// LAVAPIPE.md); the seeds kernel runs the flood's first 1-step pass itself (one pass less).
class NearestBoundaryKernel {
 public:
  /// max_distance_px > 0: only boundary pixels up to that far are needed (fewer passes; see
  /// jump_flood_steps). The morph term needs its reach, 5 px by default.
  NearestBoundaryKernel(engine::Context& context, std::uint32_t width, std::uint32_t height,
                        std::uint32_t max_distance_px = 0);
  /// labels: width * height uints. Records seeds and all passes with their barriers, for the
  /// images slots.groups needs (none when it holds no class).
  void record(engine::Recorder& rec, const engine::Buffer& labels, const ClassSlots& slots);
  /// All classes 0 .. class_count - 1 (ClassSlots::all).
  void record(engine::Recorder& rec, const engine::Buffer& labels, std::uint32_t class_count);
  /// The result for slots 4g .. 4g + 3 (valid after the recorded work ran; an image of a group
  /// not recorded holds whatever it last held).
  const engine::Image& result(std::uint32_t group) const;
  std::uint32_t passes() const { return static_cast<std::uint32_t>(steps_.size()); }

 private:
  engine::Kernel seeds_kernel_, flood_kernel_;
  std::uint32_t width_, height_;
  std::vector<int> steps_;
  std::array<std::array<engine::Image, 2>, kMaxClassGroups> images_;  // ping-pong per group
};

}  // namespace semsuper::tracker
