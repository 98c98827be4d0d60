#include "semsuper/engine/kernel.h"

#include <utility>

#include "semsuper/engine/context.h"
#include "semsuper/engine/error.h"

namespace semsuper::engine {

namespace {
VkDescriptorType descriptor_type(BindingKind kind) {
  switch (kind) {
    case BindingKind::storage_buffer:
      return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    case BindingKind::uniform_buffer:
      return VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
    case BindingKind::storage_image:
      return VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
  }
  return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
}
}  // namespace

Kernel::Kernel(Context& context, const KernelDesc& desc)
    : context_(&context),
      name_(desc.name),
      bindings_(desc.bindings),
      push_bytes_(desc.push_constant_bytes),
      local_size_(desc.local_size) {
  const auto& limits = context.info().limits;
  if (push_bytes_ > limits.max_push_constants_size)
    throw std::invalid_argument("kernel " + name_ + ": " + std::to_string(push_bytes_) +
                                " bytes of push constants exceed the device's " +
                                std::to_string(limits.max_push_constants_size));
  const std::uint64_t invocations = std::uint64_t{local_size_[0]} * local_size_[1] * local_size_[2];
  for (int i = 0; i < 3; ++i)
    if (local_size_[i] == 0 || local_size_[i] > limits.max_compute_workgroup_size[i])
      throw std::invalid_argument("kernel " + name_ + ": workgroup size outside device limits");
  if (invocations > limits.max_compute_workgroup_invocations)
    throw std::invalid_argument("kernel " + name_ + ": " + std::to_string(invocations) +
                                " invocations per workgroup exceed the device's limit");

  const VkDevice device = context.device();
  VkShaderModule module = VK_NULL_HANDLE;
  try {
    std::vector<VkDescriptorSetLayoutBinding> layout_bindings;
    for (std::uint32_t i = 0; i < bindings_.size(); ++i)
      layout_bindings.push_back(
          {i, descriptor_type(bindings_[i]), 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr});
    VkDescriptorSetLayoutCreateInfo set_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    set_info.bindingCount = static_cast<std::uint32_t>(layout_bindings.size());
    set_info.pBindings = layout_bindings.data();
    SEMSUPER_VK(vkCreateDescriptorSetLayout(device, &set_info, nullptr, &set_layout_));

    const VkPushConstantRange push_range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes_};
    VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    layout_info.setLayoutCount = 1;
    layout_info.pSetLayouts = &set_layout_;
    layout_info.pushConstantRangeCount = push_bytes_ > 0 ? 1 : 0;
    layout_info.pPushConstantRanges = &push_range;
    SEMSUPER_VK(vkCreatePipelineLayout(device, &layout_info, nullptr, &layout_));

    VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    module_info.codeSize = desc.spirv.size_bytes();
    module_info.pCode = desc.spirv.data();
    SEMSUPER_VK(vkCreateShaderModule(device, &module_info, nullptr, &module));

    // Specialisation: 0-2 workgroup size, then the kernel's own constants from id 3.
    std::vector<std::uint32_t> values(local_size_.begin(), local_size_.end());
    values.insert(values.end(), desc.spec_constants.begin(), desc.spec_constants.end());
    std::vector<VkSpecializationMapEntry> entries;
    for (std::uint32_t i = 0; i < values.size(); ++i) entries.push_back({i, i * 4u, 4});
    VkSpecializationInfo spec{};
    spec.mapEntryCount = static_cast<std::uint32_t>(entries.size());
    spec.pMapEntries = entries.data();
    spec.dataSize = values.size() * 4;
    spec.pData = values.data();

    VkComputePipelineCreateInfo pipeline_info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    pipeline_info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
    pipeline_info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    pipeline_info.stage.module = module;
    pipeline_info.stage.pName = "main";
    pipeline_info.stage.pSpecializationInfo = &spec;
    pipeline_info.layout = layout_;
    SEMSUPER_VK(vkCreateComputePipelines(device, context.pipeline_cache(), 1, &pipeline_info,
                                         nullptr, &pipeline_));
    vkDestroyShaderModule(device, module, nullptr);
  } catch (...) {
    if (module) vkDestroyShaderModule(device, module, nullptr);
    release();
    throw;
  }
}

Kernel::~Kernel() {
  release();
}

Kernel::Kernel(Kernel&& other) noexcept
    : context_(std::exchange(other.context_, nullptr)),
      name_(std::move(other.name_)),
      pipeline_(std::exchange(other.pipeline_, VK_NULL_HANDLE)),
      layout_(std::exchange(other.layout_, VK_NULL_HANDLE)),
      set_layout_(std::exchange(other.set_layout_, VK_NULL_HANDLE)),
      bindings_(std::move(other.bindings_)),
      push_bytes_(other.push_bytes_),
      local_size_(other.local_size_) {}

Kernel& Kernel::operator=(Kernel&& other) noexcept {
  if (this != &other) {
    release();
    context_ = std::exchange(other.context_, nullptr);
    name_ = std::move(other.name_);
    pipeline_ = std::exchange(other.pipeline_, VK_NULL_HANDLE);
    layout_ = std::exchange(other.layout_, VK_NULL_HANDLE);
    set_layout_ = std::exchange(other.set_layout_, VK_NULL_HANDLE);
    bindings_ = std::move(other.bindings_);
    push_bytes_ = other.push_bytes_;
    local_size_ = other.local_size_;
  }
  return *this;
}

void Kernel::release() noexcept {
  if (!context_) return;
  const VkDevice device = context_->device();
  if (pipeline_) vkDestroyPipeline(device, pipeline_, nullptr);
  if (layout_) vkDestroyPipelineLayout(device, layout_, nullptr);
  if (set_layout_) vkDestroyDescriptorSetLayout(device, set_layout_, nullptr);
  pipeline_ = VK_NULL_HANDLE;
  layout_ = VK_NULL_HANDLE;
  set_layout_ = VK_NULL_HANDLE;
}

}  // namespace semsuper::engine
