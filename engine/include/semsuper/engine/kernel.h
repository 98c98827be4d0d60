// A compute pipeline built from embedded SPIR-V, with its binding layout and push-constant size.
#pragma once
#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace semsuper::engine {

class Context;

/// What is bound at binding i of descriptor set 0.
enum class BindingKind { storage_buffer, uniform_buffer, storage_image };

struct KernelDesc {
  std::string name;                      ///< for messages and timings
  std::span<const std::uint32_t> spirv;  ///< embedded, validated at build time
  std::vector<BindingKind> bindings;     ///< binding i of set 0
  std::uint32_t push_constant_bytes = 0;
  /// Workgroup size, passed as specialisation constants 0, 1, 2 (see shaders/include/common.glsl).
  std::array<std::uint32_t, 3> local_size = {256, 1, 1};
  /// Further specialisation constants, with constant_id 3, 4, ...
  std::vector<std::uint32_t> spec_constants;
};

/// Pipeline, pipeline layout and descriptor-set layout of one kernel. Created once (at tracker
/// construction), move-only.
class Kernel {
 public:
  Kernel() = default;
  Kernel(Context& context, const KernelDesc& desc);
  ~Kernel();
  Kernel(Kernel&& other) noexcept;
  Kernel& operator=(Kernel&& other) noexcept;
  Kernel(const Kernel&) = delete;
  Kernel& operator=(const Kernel&) = delete;

  const std::string& name() const { return name_; }
  VkPipeline pipeline() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }
  const std::vector<BindingKind>& bindings() const { return bindings_; }
  std::uint32_t push_constant_bytes() const { return push_bytes_; }
  const std::array<std::uint32_t, 3>& local_size() const { return local_size_; }

 private:
  void release() noexcept;
  Context* context_ = nullptr;
  std::string name_;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  std::vector<BindingKind> bindings_;
  std::uint32_t push_bytes_ = 0;
  std::array<std::uint32_t, 3> local_size_ = {1, 1, 1};
};

}  // namespace semsuper::engine
