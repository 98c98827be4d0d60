// Nearest boundary pixels (class_boundaries + jump_flood, 1+JFA): per pixel, the nearest
// boundary pixel of each class region, for the morphing loss.
#pragma once
#include <glm/vec4.hpp>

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

/// Seeds for classes first_class .. first_class + 3 (one channel each): a pixel of class c with
/// a 4-neighbour inside the image of another class holds its own packed position, else kNoSeed.
std::vector<glm::uvec4> class_boundaries_reference(std::span<const std::uint32_t> labels,
                                                   std::uint32_t width, std::uint32_t height,
                                                   std::uint32_t first_class,
                                                   std::uint32_t class_count);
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
                                                   std::uint32_t first_class,
                                                   std::uint32_t class_count,
                                                   std::uint32_t max_distance_px = 0);
/// The exact answer by brute force (nearest boundary pixel, lowest packed value on ties), for
/// measuring how far the jump flood is from it.
std::vector<glm::uvec4> nearest_boundary_exact(std::span<const std::uint32_t> labels,
                                               std::uint32_t width, std::uint32_t height,
                                               std::uint32_t first_class,
                                               std::uint32_t class_count);

/// Once per frame: the nearest boundary pixel of every class at every pixel, as packed
/// positions in rgba32ui images (image g holds classes 4g .. 4g + 3). All four classes of an
/// image flood together, so 4 classes cost one set of passes (storage images: LAVAPIPE.md).
class NearestBoundaryKernel {
 public:
  /// max_distance_px > 0: only boundary pixels up to that far are needed (fewer passes; see
  /// jump_flood_steps). The morph term needs its reach, 5 px by default.
  NearestBoundaryKernel(engine::Context& context, std::uint32_t width, std::uint32_t height,
                        std::uint32_t max_distance_px = 0);
  /// labels: width * height uints. Records seeds and all passes with their barriers.
  void record(engine::Recorder& rec, const engine::Buffer& labels, std::uint32_t class_count);
  /// The result for classes 4g .. 4g + 3 (valid after the recorded work ran).
  const engine::Image& result(std::uint32_t group) const;
  std::uint32_t passes() const { return static_cast<std::uint32_t>(steps_.size()); }

 private:
  engine::Kernel seeds_kernel_, flood_kernel_;
  std::uint32_t width_, height_;
  std::vector<int> steps_;
  std::array<std::array<engine::Image, 2>, kMaxClassGroups> images_;  // ping-pong per group
};

}  // namespace semsuper::tracker
