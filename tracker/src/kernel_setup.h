// Shared by the kernel wrappers (implementation detail of tracker/): kernel descriptions from
// the embedded SPIR-V and the push-constant pieces every per-pixel kernel needs.
#pragma once
#include <semsuper/kernel_params.h>

#include <array>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <vector>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/kernel.h"
#include "semsuper/shaders/kernel_id.h"
#include "semsuper/tracker/camera.h"
#include "semsuper/tracker/surfel_map.h"

namespace semsuper::tracker::detail {

/// Binding kinds, short: the wrappers list a kernel's bindings in the shader's order.
inline constexpr engine::BindingKind B = engine::BindingKind::storage_buffer;
inline constexpr engine::BindingKind I = engine::BindingKind::storage_image;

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

/// Graphs up to this size have their node tables in uniform buffers (48 bytes a node; see
/// shaders/include/node_tables.glsl); larger ones use the kernels' *_many variants.
inline constexpr std::size_t kMaxUniformNodes = 1024;
inline bool nodes_in_uniform(const engine::Buffer& node_table) {
  return node_table.size_bytes() <= kMaxUniformNodes * 48;
}
/// `bindings` with the node-table slots as uniform buffers.
inline std::vector<engine::BindingKind> with_uniform(std::vector<engine::BindingKind> bindings,
                                                     std::initializer_list<std::size_t> slots) {
  for (auto s : slots) bindings[s] = engine::BindingKind::uniform_buffer;
  return bindings;
}

inline gpu::CameraParams camera_params(const CameraIntrinsics& c) {
  gpu::CameraParams p{};
  p.intrinsics = {c.fx, c.fy, c.cx, c.cy};
  p.width = c.width;
  p.height = c.height;
  return p;
}

inline gpu::RigidParams rigid_params(const Rigid& r) {
  gpu::RigidParams p{};
  p.q = r.q;
  p.t = glm::vec4(r.t, 0.0f);
  return p;
}

/// A view's buffer that a kernel needs: throws naming the kernel and the missing piece.
template <class T>
const T& need(const T* resource, const char* kernel, const char* what) {
  if (!resource) throw std::invalid_argument(std::string(kernel) + ": no " + what + " bound");
  return *resource;
}

}  // namespace semsuper::tracker::detail
