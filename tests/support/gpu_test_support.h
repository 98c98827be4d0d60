// Shared helpers of the kernel tests.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "semsuper/engine/context.h"
#include "semsuper/io/camera_file.h"
#include "semsuper/tracker/camera.h"

namespace semsuper::test {

inline constexpr int kSkipExitCode = 77;

/// The test process's Vulkan context (validation on). Skips or fails the run without a device.
engine::Context& gpu();

/// Validation messages since the last call (and clears them).
std::vector<std::string> take_validation_messages();

/// A test scene (any type with `nodes` and `surfels.node_ids`) whose graph holds its nodes three
/// times over, with the surfels spread over the copies: graphs over 1024 nodes take the kernels'
/// *_many variants, and high node ids are read. The rows and warps equal the original scene's.
/// The tracker's intrinsics of a (synthetic) camera.
inline tracker::CameraIntrinsics intrinsics_of(const io::CameraInfo& c) {
  return {static_cast<float>(c.fx),
          static_cast<float>(c.fy),
          static_cast<float>(c.cx),
          static_cast<float>(c.cy),
          c.width,
          c.height};
}

template <class Scene>
Scene with_node_copies(Scene s) {
  const std::size_t n = s.nodes.size();
  for (int copy = 1; copy < 3; ++copy)
    for (std::size_t j = 0; j < n; ++j) s.nodes.push_back(s.nodes[j]);
  for (std::size_t i = 0; i < s.surfels.size(); ++i)
    for (int k = 0; k < 4; ++k) s.surfels.node_ids[i][k] += static_cast<std::uint32_t>((i % 3) * n);
  return s;
}

}  // namespace semsuper::test

/// Asserts that nothing since the last check raised a Vulkan validation message.
#define REQUIRE_NO_VALIDATION_MESSAGES()                                             \
  do {                                                                               \
    const auto semsuper_messages_ = ::semsuper::test::take_validation_messages();    \
    INFO((semsuper_messages_.empty() ? std::string() : semsuper_messages_.front())); \
    REQUIRE(semsuper_messages_.empty());                                             \
  } while (0)
