// Shared by the kernel wrappers (implementation detail of tracker/): kernel descriptions from
// the embedded SPIR-V and the push-constant pieces every per-pixel kernel needs.
#pragma once
#include <semsuper/kernel_params.h>

#include <array>
#include <string>
#include <vector>

#include "semsuper/engine/kernel.h"
#include "semsuper/shaders/kernel_id.h"
#include "semsuper/tracker/camera.h"

namespace semsuper::tracker::detail {

/// 2-D kernels run 16x16 tiles, 1-D kernels 256 invocations: 256 per group, the streaming size
/// LAVAPIPE.md recommends.
inline engine::KernelDesc kernel_desc(shaders::KernelId id,
                                      std::vector<engine::BindingKind> bindings,
                                      std::uint32_t push_bytes, bool two_d,
                                      std::vector<std::uint32_t> spec_constants = {}) {
  const auto& k = shaders::embedded_kernel(id);
  return {std::string(k.name),
          k.spirv,
          std::move(bindings),
          push_bytes,
          two_d ? std::array<std::uint32_t, 3>{16, 16, 1} : std::array<std::uint32_t, 3>{256, 1, 1},
          std::move(spec_constants)};
}

inline gpu::CameraParams camera_params(const CameraIntrinsics& c) {
  gpu::CameraParams p{};
  p.intrinsics = {c.fx, c.fy, c.cx, c.cy};
  p.width = c.width;
  p.height = c.height;
  return p;
}

}  // namespace semsuper::tracker::detail
