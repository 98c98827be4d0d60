#include "semsuper/engine/recorder.h"

#include <algorithm>
#include <stdexcept>

#include "semsuper/engine/context.h"
#include "semsuper/engine/error.h"

namespace semsuper::engine {

namespace {
constexpr std::uint32_t kSetsPerPool = 256;

std::uint32_t div_up(std::uint32_t n, std::uint32_t d) {
  return n == 0 ? 0 : (n + d - 1) / d;
}
}  // namespace

Recorder::Recorder(Context& context, std::uint32_t max_stages)
    : context_(context), max_stages_(max_stages) {
  const VkDevice device = context.device();
  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool_info.queueFamilyIndex = context.queue_family();
  SEMSUPER_VK(vkCreateCommandPool(device, &pool_info, nullptr, &pool_));
  VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  alloc.commandPool = pool_;
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  SEMSUPER_VK(vkAllocateCommandBuffers(device, &alloc, &cmd_));
  VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  SEMSUPER_VK(vkCreateFence(device, &fence_info, nullptr, &fence_));
  if (context.info().limits.timestamps && max_stages_ > 0) {
    VkQueryPoolCreateInfo query_info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    query_info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    query_info.queryCount = 2 * max_stages_;
    SEMSUPER_VK(vkCreateQueryPool(device, &query_info, nullptr, &query_pool_));
    if (context.profile_kernels()) {
      query_info.queryCount = 2 * kMaxProfiledDispatches;
      SEMSUPER_VK(vkCreateQueryPool(device, &query_info, nullptr, &kernel_pool_));
    }
  }
}

Recorder::~Recorder() {
  const VkDevice device = context_.device();
  // A submission still running (an exception between submit() and wait()) is waited for: its
  // command buffer and descriptor sets are about to be freed.
  if (in_flight_) vkWaitForFences(device, 1, &fence_, VK_TRUE, UINT64_MAX);
  if (fence_) vkDestroyFence(device, fence_, nullptr);
  if (recording_) {  // abandoned recording (an exception mid-frame): end it so it can be freed
    vkEndCommandBuffer(cmd_);
  }
  for (auto pool : descriptor_pools_) vkDestroyDescriptorPool(device, pool, nullptr);
  if (query_pool_) vkDestroyQueryPool(device, query_pool_, nullptr);
  if (kernel_pool_) vkDestroyQueryPool(device, kernel_pool_, nullptr);
  if (pool_) vkDestroyCommandPool(device, pool_, nullptr);
}

void Recorder::begin_command_buffer() {
  SEMSUPER_VK(vkResetCommandBuffer(cmd_, 0));
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  SEMSUPER_VK(vkBeginCommandBuffer(cmd_, &begin));
  recording_ = true;
}

void Recorder::begin() {
  if (recording_) throw std::logic_error("Recorder::begin: already recording");
  if (in_flight_) throw std::logic_error("Recorder::begin: the last submission needs wait()");
  for (auto pool : descriptor_pools_)
    SEMSUPER_VK(vkResetDescriptorPool(context_.device(), pool, 0));
  current_descriptor_pool_ = 0;
  stage_names_.clear();
  stage_times_.clear();
  stage_open_ = false;
  dispatch_count_ = 0;
  kernel_names_.clear();
  kernel_times_.clear();
  begin_command_buffer();
  if (query_pool_) vkCmdResetQueryPool(cmd_, query_pool_, 0, 2 * max_stages_);
  if (kernel_pool_) vkCmdResetQueryPool(cmd_, kernel_pool_, 0, 2 * kMaxProfiledDispatches);
}

VkDescriptorSet Recorder::allocate_set(VkDescriptorSetLayout layout) {
  for (;;) {
    if (current_descriptor_pool_ == descriptor_pools_.size()) {
      const VkDescriptorPoolSize sizes[] = {
          {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSetsPerPool * 8},
          {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, kSetsPerPool * 2},
          {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, kSetsPerPool * 4},
      };
      VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
      info.maxSets = kSetsPerPool;
      info.poolSizeCount = 3;
      info.pPoolSizes = sizes;
      VkDescriptorPool pool = VK_NULL_HANDLE;
      SEMSUPER_VK(vkCreateDescriptorPool(context_.device(), &info, nullptr, &pool));
      descriptor_pools_.push_back(pool);
    }
    VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    alloc.descriptorPool = descriptor_pools_[current_descriptor_pool_];
    alloc.descriptorSetCount = 1;
    alloc.pSetLayouts = &layout;
    VkDescriptorSet set = VK_NULL_HANDLE;
    const VkResult r = vkAllocateDescriptorSets(context_.device(), &alloc, &set);
    if (r == VK_SUCCESS) return set;
    if (r != VK_ERROR_OUT_OF_POOL_MEMORY && r != VK_ERROR_FRAGMENTED_POOL)
      throw VulkanError(r, "vkAllocateDescriptorSets");
    ++current_descriptor_pool_;  // this pool is full: move on to the next (or a new one)
  }
}

void Recorder::dispatch_raw(const Kernel& kernel, std::initializer_list<Resource> resources,
                            const void* params, std::uint32_t params_bytes, Extent3 invocations) {
  if (!recording_) throw std::logic_error("Recorder::dispatch: call begin() first");
  if (resources.size() != kernel.bindings().size())
    throw std::invalid_argument("kernel " + kernel.name() + ": " +
                                std::to_string(resources.size()) + " resources bound, it has " +
                                std::to_string(kernel.bindings().size()) + " bindings");
  if (params_bytes != kernel.push_constant_bytes())
    throw std::invalid_argument("kernel " + kernel.name() + ": " + std::to_string(params_bytes) +
                                " bytes of push constants, it declares " +
                                std::to_string(kernel.push_constant_bytes()));
  const auto& local = kernel.local_size();
  const std::uint32_t groups[3] = {div_up(invocations.x, local[0]), div_up(invocations.y, local[1]),
                                   div_up(invocations.z, local[2])};
  const auto& max_groups = context_.info().limits.max_compute_workgroup_count;
  for (int i = 0; i < 3; ++i)
    if (groups[i] > max_groups[i])
      throw std::invalid_argument("kernel " + kernel.name() + ": " + std::to_string(groups[i]) +
                                  " workgroups in dimension " + std::to_string(i) +
                                  " exceed the device's " + std::to_string(max_groups[i]));
  if (groups[0] == 0 || groups[1] == 0 || groups[2] == 0) return;  // nothing to do

  const VkDescriptorSet set = allocate_set(kernel.set_layout());
  std::vector<VkDescriptorBufferInfo> buffer_infos(resources.size());
  std::vector<VkDescriptorImageInfo> image_infos(resources.size());
  std::vector<VkWriteDescriptorSet> writes;
  std::uint32_t i = 0;
  for (const Resource& r : resources) {
    VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w.dstSet = set;
    w.dstBinding = i;
    w.descriptorCount = 1;
    switch (kernel.bindings()[i]) {
      case BindingKind::storage_buffer:
      case BindingKind::uniform_buffer:
        if (!r.buffer)
          throw std::invalid_argument("kernel " + kernel.name() + ": binding " + std::to_string(i) +
                                      " needs a buffer");
        w.descriptorType = kernel.bindings()[i] == BindingKind::storage_buffer
                               ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER
                               : VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
        buffer_infos[i] = {r.buffer, 0, VK_WHOLE_SIZE};
        w.pBufferInfo = &buffer_infos[i];
        break;
      case BindingKind::storage_image:
        if (!r.view)
          throw std::invalid_argument("kernel " + kernel.name() + ": binding " + std::to_string(i) +
                                      " needs an image");
        w.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
        image_infos[i] = {VK_NULL_HANDLE, r.view, VK_IMAGE_LAYOUT_GENERAL};
        w.pImageInfo = &image_infos[i];
        break;
    }
    writes.push_back(w);
    ++i;
  }
  vkUpdateDescriptorSets(context_.device(), static_cast<std::uint32_t>(writes.size()),
                         writes.data(), 0, nullptr);
  vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, kernel.pipeline());
  vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, kernel.layout(), 0, 1, &set, 0,
                          nullptr);
  if (params_bytes > 0)
    vkCmdPushConstants(cmd_, kernel.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, params_bytes, params);
  const bool timed = kernel_pool_ && kernel_names_.size() < kMaxProfiledDispatches;
  const auto q = static_cast<std::uint32_t>(2 * kernel_names_.size());
  if (timed) vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, kernel_pool_, q);
  vkCmdDispatch(cmd_, groups[0], groups[1], groups[2]);
  if (timed) {
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, kernel_pool_, q + 1);
    kernel_names_.push_back(kernel.name());
  }
  ++dispatch_count_;
  if (context_.wait_after_each_dispatch()) flush_for_debug();
}

void Recorder::barrier() {
  if (!recording_) throw std::logic_error("Recorder::barrier: call begin() first");
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  b.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  b.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                    VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT |
                    VK_ACCESS_HOST_READ_BIT | VK_ACCESS_UNIFORM_READ_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT |
                           VK_PIPELINE_STAGE_HOST_BIT,
                       0, 1, &b, 0, nullptr, 0, nullptr);
}

void Recorder::copy(const Buffer& src, const Buffer& dst, VkDeviceSize bytes) {
  if (!recording_) throw std::logic_error("Recorder::copy: call begin() first");
  if (bytes > src.size_bytes() || bytes > dst.size_bytes())
    throw std::out_of_range("Recorder::copy: " + std::to_string(bytes) + " bytes exceed a buffer");
  if (bytes == 0) return;
  const VkBufferCopy region{0, 0, bytes};
  vkCmdCopyBuffer(cmd_, src.handle(), dst.handle(), 1, &region);
}

void Recorder::fill(const Buffer& dst, std::uint32_t value) {
  if (!recording_) throw std::logic_error("Recorder::fill: call begin() first");
  if (dst.size_bytes() == 0) return;
  vkCmdFillBuffer(cmd_, dst.handle(), 0, VK_WHOLE_SIZE, value);
}

void Recorder::begin_stage(const std::string& name) {
  if (!recording_) throw std::logic_error("Recorder::begin_stage: call begin() first");
  if (stage_open_)
    throw std::logic_error("Recorder::begin_stage: stage '" + stage_names_.back() +
                           "' is still open (stages do not nest)");
  if (stage_names_.size() >= max_stages_)
    throw std::length_error("Recorder: more than " + std::to_string(max_stages_) + " stages");
  stage_names_.push_back(name);
  stage_open_ = true;
  if (query_pool_)
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, query_pool_,
                        2 * static_cast<std::uint32_t>(stage_names_.size() - 1));
}

void Recorder::end_stage() {
  if (!stage_open_) throw std::logic_error("Recorder::end_stage: no open stage");
  stage_open_ = false;
  if (query_pool_)
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, query_pool_,
                        2 * static_cast<std::uint32_t>(stage_names_.size() - 1) + 1);
}

void Recorder::flush_for_debug() {
  SEMSUPER_VK(vkEndCommandBuffer(cmd_));
  recording_ = false;
  context_.submit_and_wait(cmd_);
  begin_command_buffer();
}

void Recorder::submit_and_wait() {
  submit();
  wait();
}

void Recorder::submit() {
  if (!recording_) throw std::logic_error("Recorder::submit: call begin() first");
  if (stage_open_) end_stage();
  barrier();  // results visible to the host and to the next recording
  recording_ = false;
  SEMSUPER_VK(vkEndCommandBuffer(cmd_));
  context_.submit(cmd_, fence_);
  in_flight_ = true;
}

void Recorder::wait() {
  if (!in_flight_) throw std::logic_error("Recorder::wait: nothing submitted");
  SEMSUPER_VK(vkWaitForFences(context_.device(), 1, &fence_, VK_TRUE, UINT64_MAX));
  in_flight_ = false;

  stage_times_.clear();
  // Each interval's length in ms: `count` (begin, end) timestamp pairs from `pool`.
  auto intervals = [&](VkQueryPool pool, std::size_t count) {
    std::vector<std::uint64_t> ticks(2 * count);
    SEMSUPER_VK(vkGetQueryPoolResults(
        context_.device(), pool, 0, static_cast<std::uint32_t>(ticks.size()),
        ticks.size() * sizeof(std::uint64_t), ticks.data(), sizeof(std::uint64_t),
        VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
    const double period_ms = context_.info().limits.timestamp_period_ns * 1e-6;
    std::vector<double> ms(count);
    for (std::size_t i = 0; i < count; ++i)
      ms[i] = static_cast<double>(ticks[2 * i + 1] - ticks[2 * i]) * period_ms;
    return ms;
  };
  if (query_pool_ && !stage_names_.empty()) {
    const auto ms = intervals(query_pool_, stage_names_.size());
    for (std::size_t i = 0; i < stage_names_.size(); ++i)
      stage_times_.push_back({stage_names_[i], ms[i]});
  }
  if (!kernel_names_.empty()) {
    const auto ms = intervals(kernel_pool_, kernel_names_.size());
    for (std::size_t i = 0; i < kernel_names_.size(); ++i) {
      auto it = std::find_if(kernel_times_.begin(), kernel_times_.end(),
                             [&](const StageTime& t) { return t.name == kernel_names_[i]; });
      if (it == kernel_times_.end())
        kernel_times_.push_back({kernel_names_[i], ms[i]});
      else
        it->gpu_ms += ms[i];
    }
    kernel_names_.clear();
  }
}

}  // namespace semsuper::engine
