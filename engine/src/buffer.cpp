#include "semsuper/engine/buffer.h"

#include <algorithm>
#include <cstring>
#include <string>
#include <utility>

#include "semsuper/engine/context.h"
#include "semsuper/engine/error.h"

namespace semsuper::engine {

namespace {

constexpr VkBufferUsageFlags kUsage =
    VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT |
    VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
constexpr VkMemoryPropertyFlags kHostAccess =
    VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;

// A host-visible buffer for transfers to and from memory the host cannot map.
struct Staging {
  Staging(Context& context, VkDeviceSize size) : device(context.device()) {
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = size;
    info.usage = VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    SEMSUPER_VK(vkCreateBuffer(device, &info, nullptr, &buffer));
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(device, buffer, &req);
    VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    alloc.allocationSize = req.size;
    alloc.memoryTypeIndex = context.find_memory_type(req.memoryTypeBits, kHostAccess,
                                                     VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
    SEMSUPER_VK(vkAllocateMemory(device, &alloc, nullptr, &memory));
    SEMSUPER_VK(vkBindBufferMemory(device, buffer, memory, 0));
    SEMSUPER_VK(vkMapMemory(device, memory, 0, VK_WHOLE_SIZE, 0, &mapped));
  }
  ~Staging() {
    if (memory) vkFreeMemory(device, memory, nullptr);
    if (buffer) vkDestroyBuffer(device, buffer, nullptr);
  }
  Staging(const Staging&) = delete;
  Staging& operator=(const Staging&) = delete;

  VkDevice device;
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  void* mapped = nullptr;
};

// A refused allocation explains itself: the size asked for against the device's memory and its
// storage-buffer limit (a huge camera, or a model far beyond the parameters' limits).
[[noreturn]] void explain_refusal(const VulkanError& e, const Context& context, VkDeviceSize size) {
  if (e.result() != VK_ERROR_OUT_OF_DEVICE_MEMORY && e.result() != VK_ERROR_OUT_OF_HOST_MEMORY)
    throw e;
  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(context.physical_device(), &mem);
  VkDeviceSize largest = 0;
  for (std::uint32_t h = 0; h < mem.memoryHeapCount; ++h)
    largest = std::max(largest, mem.memoryHeaps[h].size);
  const auto mib = [](VkDeviceSize b) {
    return std::to_string((b + (1u << 20) - 1) >> 20) + " MiB";
  };
  throw VulkanError(e.result(), e.call() + " for a buffer of " + mib(size) + " (device " +
                                    context.info().name + ": largest memory heap " + mib(largest) +
                                    ", storage buffers up to " +
                                    mib(context.info().limits.max_storage_buffer_range) +
                                    "; a smaller image or model needs less)");
}

void check_range(VkDeviceSize offset, std::size_t bytes, VkDeviceSize size, const char* what) {
  if (offset + bytes > size)
    throw std::out_of_range(std::string(what) + ": " + std::to_string(bytes) + " bytes at offset " +
                            std::to_string(offset) + " exceed the buffer's " +
                            std::to_string(size) + " bytes");
}

}  // namespace

Buffer::Buffer(Context& context, VkDeviceSize size_bytes) : context_(&context), size_(size_bytes) {
  const VkDevice device = context.device();
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = size_bytes > 0 ? size_bytes : 4;  // Vulkan forbids empty buffers
  info.usage = kUsage;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  try {
    SEMSUPER_VK(vkCreateBuffer(device, &info, nullptr, &buffer_));
  } catch (const VulkanError& e) {
    explain_refusal(e, context, info.size);
  }
  try {
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(device, buffer_, &req);
    VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    alloc.allocationSize = req.size;
    alloc.memoryTypeIndex = context.find_memory_type(
        req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, kHostAccess);
    try {
      SEMSUPER_VK(vkAllocateMemory(device, &alloc, nullptr, &memory_));
    } catch (const VulkanError& e) {
      explain_refusal(e, context, alloc.allocationSize);
    }
    SEMSUPER_VK(vkBindBufferMemory(device, buffer_, memory_, 0));
    const VkMemoryPropertyFlags flags = context.memory_type_flags(alloc.memoryTypeIndex);
    if ((flags & kHostAccess) == kHostAccess) {
      SEMSUPER_VK(vkMapMemory(device, memory_, 0, VK_WHOLE_SIZE, 0, &mapped_));
      cached_ = (flags & VK_MEMORY_PROPERTY_HOST_CACHED_BIT) != 0;
    }
  } catch (...) {
    release();
    throw;
  }
}

Buffer::~Buffer() {
  release();
}

Buffer::Buffer(Buffer&& other) noexcept
    : context_(std::exchange(other.context_, nullptr)),
      buffer_(std::exchange(other.buffer_, VK_NULL_HANDLE)),
      memory_(std::exchange(other.memory_, VK_NULL_HANDLE)),
      size_(std::exchange(other.size_, 0)),
      mapped_(std::exchange(other.mapped_, nullptr)),
      cached_(std::exchange(other.cached_, false)) {}

Buffer& Buffer::operator=(Buffer&& other) noexcept {
  if (this != &other) {
    release();
    context_ = std::exchange(other.context_, nullptr);
    buffer_ = std::exchange(other.buffer_, VK_NULL_HANDLE);
    memory_ = std::exchange(other.memory_, VK_NULL_HANDLE);
    size_ = std::exchange(other.size_, 0);
    mapped_ = std::exchange(other.mapped_, nullptr);
    cached_ = std::exchange(other.cached_, false);
  }
  return *this;
}

void Buffer::release() noexcept {
  if (!context_) return;
  if (memory_) vkFreeMemory(context_->device(), memory_, nullptr);
  if (buffer_) vkDestroyBuffer(context_->device(), buffer_, nullptr);
  memory_ = VK_NULL_HANDLE;
  buffer_ = VK_NULL_HANDLE;
  mapped_ = nullptr;
  cached_ = false;
}

void Buffer::upload_bytes(std::span<const std::byte> data, VkDeviceSize offset) {
  check_range(offset, data.size(), size_, "Buffer::upload");
  if (data.empty()) return;
  if (mapped_) {
    std::memcpy(static_cast<std::byte*>(mapped_) + offset, data.data(), data.size());
    return;
  }
  Staging staging(*context_, data.size());
  std::memcpy(staging.mapped, data.data(), data.size());
  context_->run_one_shot([&](VkCommandBuffer cmd) {
    const VkBufferCopy region{0, offset, data.size()};
    vkCmdCopyBuffer(cmd, staging.buffer, buffer_, 1, &region);
  });
}

const std::byte* Buffer::host_view() const {
  return cached_ && context_->read_in_place() ? static_cast<const std::byte*>(mapped_) : nullptr;
}

void Buffer::download_bytes(std::span<std::byte> data, VkDeviceSize offset) const {
  check_range(offset, data.size(), size_, "Buffer::download");
  if (data.empty()) return;
  if (cached_) {
    std::memcpy(data.data(), static_cast<const std::byte*>(mapped_) + offset, data.size());
    return;
  }
  Staging staging(*context_, data.size());
  context_->run_one_shot([&](VkCommandBuffer cmd) {
    const VkBufferCopy region{offset, 0, data.size()};
    vkCmdCopyBuffer(cmd, buffer_, staging.buffer, 1, &region);
    VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    barrier.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    barrier.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1,
                         &barrier, 0, nullptr, 0, nullptr);
  });
  std::memcpy(data.data(), staging.mapped, data.size());
}

}  // namespace semsuper::engine
