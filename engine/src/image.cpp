#include "semsuper/engine/image.h"

#include <cstring>
#include <utility>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/context.h"
#include "semsuper/engine/error.h"

namespace semsuper::engine {

VkFormat vk_format(ImageFormat format) {
  switch (format) {
    case ImageFormat::r32f:
      return VK_FORMAT_R32_SFLOAT;
    case ImageFormat::r32i:
      return VK_FORMAT_R32_SINT;
    case ImageFormat::r32ui:
      return VK_FORMAT_R32_UINT;
    case ImageFormat::rg32f:
      return VK_FORMAT_R32G32_SFLOAT;
    case ImageFormat::rgba32f:
      return VK_FORMAT_R32G32B32A32_SFLOAT;
    case ImageFormat::rgba32ui:
      return VK_FORMAT_R32G32B32A32_UINT;
    case ImageFormat::rgba8:
      return VK_FORMAT_R8G8B8A8_UNORM;
  }
  return VK_FORMAT_UNDEFINED;
}

std::size_t texel_bytes(ImageFormat format) {
  switch (format) {
    case ImageFormat::r32f:
    case ImageFormat::r32i:
    case ImageFormat::r32ui:
    case ImageFormat::rgba8:
      return 4;
    case ImageFormat::rg32f:
      return 8;
    case ImageFormat::rgba32f:
    case ImageFormat::rgba32ui:
      return 16;
  }
  return 0;
}

const char* format_name(ImageFormat format) {
  switch (format) {
    case ImageFormat::r32f:
      return "r32f";
    case ImageFormat::r32i:
      return "r32i";
    case ImageFormat::r32ui:
      return "r32ui";
    case ImageFormat::rg32f:
      return "rg32f";
    case ImageFormat::rgba32f:
      return "rgba32f";
    case ImageFormat::rgba32ui:
      return "rgba32ui";
    case ImageFormat::rgba8:
      return "rgba8";
  }
  return "?";
}

namespace {
VkImageSubresourceRange colour_range() {
  return {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
}
VkBufferImageCopy whole_image(std::uint32_t w, std::uint32_t h) {
  VkBufferImageCopy region{};
  region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.imageExtent = {w, h, 1};
  return region;
}
}  // namespace

Image::Image(Context& context, std::uint32_t width, std::uint32_t height, ImageFormat format)
    : context_(&context), width_(width), height_(height), format_(format) {
  if (width == 0 || height == 0 || width > context.info().limits.max_image_dimension_2d ||
      height > context.info().limits.max_image_dimension_2d)
    throw std::invalid_argument("Image: size " + std::to_string(width) + "x" +
                                std::to_string(height) + " is outside the device's limits");
  const VkDevice device = context.device();
  VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
  info.imageType = VK_IMAGE_TYPE_2D;
  info.format = vk_format(format);
  info.extent = {width, height, 1};
  info.mipLevels = 1;
  info.arrayLayers = 1;
  info.samples = VK_SAMPLE_COUNT_1_BIT;
  info.tiling = VK_IMAGE_TILING_OPTIMAL;
  info.usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT |
               VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  SEMSUPER_VK(vkCreateImage(device, &info, nullptr, &image_));
  try {
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(device, image_, &req);
    VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    alloc.allocationSize = req.size;
    alloc.memoryTypeIndex =
        context.find_memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    SEMSUPER_VK(vkAllocateMemory(device, &alloc, nullptr, &memory_));
    SEMSUPER_VK(vkBindImageMemory(device, image_, memory_, 0));

    VkImageViewCreateInfo view_info{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    view_info.image = image_;
    view_info.viewType = VK_IMAGE_VIEW_TYPE_2D;
    view_info.format = info.format;
    view_info.subresourceRange = colour_range();
    SEMSUPER_VK(vkCreateImageView(device, &view_info, nullptr, &view_));

    // Cleared to zero, then GENERAL: the layout for storage access between transfers.
    context.run_one_shot([&](VkCommandBuffer cmd) {
      VkImageMemoryBarrier barrier{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
      barrier.srcAccessMask = 0;
      barrier.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
      barrier.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
      barrier.newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
      barrier.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
      barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
      barrier.image = image_;
      barrier.subresourceRange = colour_range();
      vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                           0, 0, nullptr, 0, nullptr, 1, &barrier);
      const VkClearColorValue zero{};
      const auto range = colour_range();
      vkCmdClearColorImage(cmd, image_, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &zero, 1, &range);
      barrier.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
      barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                              VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
      barrier.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
      barrier.newLayout = VK_IMAGE_LAYOUT_GENERAL;
      vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT,
                           VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0,
                           0, nullptr, 0, nullptr, 1, &barrier);
    });
  } catch (...) {
    release();
    throw;
  }
}

Image::~Image() {
  release();
}

Image::Image(Image&& other) noexcept
    : context_(std::exchange(other.context_, nullptr)),
      image_(std::exchange(other.image_, VK_NULL_HANDLE)),
      view_(std::exchange(other.view_, VK_NULL_HANDLE)),
      memory_(std::exchange(other.memory_, VK_NULL_HANDLE)),
      width_(std::exchange(other.width_, 0)),
      height_(std::exchange(other.height_, 0)),
      format_(other.format_) {}

Image& Image::operator=(Image&& other) noexcept {
  if (this != &other) {
    release();
    context_ = std::exchange(other.context_, nullptr);
    image_ = std::exchange(other.image_, VK_NULL_HANDLE);
    view_ = std::exchange(other.view_, VK_NULL_HANDLE);
    memory_ = std::exchange(other.memory_, VK_NULL_HANDLE);
    width_ = std::exchange(other.width_, 0);
    height_ = std::exchange(other.height_, 0);
    format_ = other.format_;
  }
  return *this;
}

void Image::release() noexcept {
  if (!context_) return;
  const VkDevice device = context_->device();
  if (view_) vkDestroyImageView(device, view_, nullptr);
  if (image_) vkDestroyImage(device, image_, nullptr);
  if (memory_) vkFreeMemory(device, memory_, nullptr);
  view_ = VK_NULL_HANDLE;
  image_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
}

// Full barrier plus layout change around a transfer; outside transfers the image stays GENERAL.
void Image::transition(VkCommandBuffer cmd, VkImageLayout from, VkImageLayout to) const {
  VkImageMemoryBarrier barrier{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
  barrier.srcAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                          VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  barrier.dstAccessMask = barrier.srcAccessMask;
  barrier.oldLayout = from;
  barrier.newLayout = to;
  barrier.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  barrier.image = image_;
  barrier.subresourceRange = colour_range();
  const VkPipelineStageFlags stages =
      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  vkCmdPipelineBarrier(cmd, stages, stages, 0, 0, nullptr, 0, nullptr, 1, &barrier);
}

void Image::upload_bytes(std::span<const std::byte> data) {
  if (data.size() != size_bytes())
    throw std::invalid_argument("Image::upload: " + std::to_string(data.size()) +
                                " bytes for an image of " + std::to_string(size_bytes()));
  Buffer staging(*context_, data.size());
  upload_bytes(data, staging);
}

void Image::upload_bytes(std::span<const std::byte> data, Buffer& staging) {
  if (data.size() != size_bytes())
    throw std::invalid_argument("Image::upload: " + std::to_string(data.size()) +
                                " bytes for an image of " + std::to_string(size_bytes()));
  staging.upload_bytes(data);  // checks that it fits
  context_->run_one_shot([&](VkCommandBuffer cmd) {
    transition(cmd, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL);
    const auto region = whole_image(width_, height_);
    vkCmdCopyBufferToImage(cmd, staging.handle(), image_, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1,
                           &region);
    transition(cmd, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL);
  });
}

void Image::download_bytes(std::span<std::byte> data) const {
  if (data.size() != size_bytes())
    throw std::invalid_argument("Image::download: " + std::to_string(data.size()) +
                                " bytes for an image of " + std::to_string(size_bytes()));
  Buffer staging(*context_, data.size());
  context_->run_one_shot([&](VkCommandBuffer cmd) {
    transition(cmd, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
    const auto region = whole_image(width_, height_);
    vkCmdCopyImageToBuffer(cmd, image_, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, staging.handle(), 1,
                           &region);
    transition(cmd, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL);
  });
  staging.download_bytes(data);
}

}  // namespace semsuper::engine
