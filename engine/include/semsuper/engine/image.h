// 2-D storage images: the fast layout for stencil passes on lavapipe (LAVAPIPE.md).
#pragma once
#include <vulkan/vulkan.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace semsuper::engine {

class Context;
class Buffer;

enum class ImageFormat { r32f, r32i, r32ui, rg32f, rgba32f, rgba32ui, rgba8 };

VkFormat vk_format(ImageFormat format);
std::size_t texel_bytes(ImageFormat format);
const char* format_name(ImageFormat format);

/// A device-local 2-D image usable as a storage image, in VK_IMAGE_LAYOUT_GENERAL between
/// transfers. Upload and download copy tightly packed rows through a staging buffer.
class Image {
 public:
  Image() = default;
  Image(Context& context, std::uint32_t width, std::uint32_t height, ImageFormat format);
  ~Image();
  Image(Image&& other) noexcept;
  Image& operator=(Image&& other) noexcept;
  Image(const Image&) = delete;
  Image& operator=(const Image&) = delete;

  VkImage handle() const { return image_; }
  VkImageView view() const { return view_; }
  std::uint32_t width() const { return width_; }
  std::uint32_t height() const { return height_; }
  ImageFormat format() const { return format_; }
  std::size_t size_bytes() const { return std::size_t{width_} * height_ * texel_bytes(format_); }

  void upload_bytes(std::span<const std::byte> data);
  /// The same through the caller's staging buffer (at least size_bytes()), kept across uploads
  /// so that an image uploaded every frame does not allocate and fault in fresh memory each time.
  void upload_bytes(std::span<const std::byte> data, Buffer& staging);
  void download_bytes(std::span<std::byte> data) const;

  /// Typed transfers: T is one texel (float, glm::vec4, ...) and must match the format's size.
  template <class T>
  void upload(std::span<const T> texels) {
    check_texel<T>(texels.size());
    upload_bytes(std::as_bytes(texels));
  }
  template <class T>
  void upload(std::span<const T> texels, Buffer& staging) {
    check_texel<T>(texels.size());
    upload_bytes(std::as_bytes(texels), staging);
  }
  template <class T>
  std::vector<T> download() const {
    std::vector<T> out(std::size_t{width_} * height_);
    check_texel<T>(out.size());
    download_bytes(std::as_writable_bytes(std::span<T>(out)));
    return out;
  }

 private:
  template <class T>
  void check_texel(std::size_t count) const {
    static_assert(std::is_trivially_copyable_v<T>);
    if (sizeof(T) != texel_bytes(format_) || count != std::size_t{width_} * height_)
      throw std::invalid_argument(std::string("Image: ") + std::to_string(count) + " texels of " +
                                  std::to_string(sizeof(T)) + " bytes do not match a " +
                                  std::to_string(width_) + "x" + std::to_string(height_) + " " +
                                  format_name(format_) + " image");
  }
  void release() noexcept;
  void transition(VkCommandBuffer cmd, VkImageLayout from, VkImageLayout to) const;

  Context* context_ = nullptr;
  VkImage image_ = VK_NULL_HANDLE;
  VkImageView view_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  std::uint32_t width_ = 0;
  std::uint32_t height_ = 0;
  ImageFormat format_ = ImageFormat::r32f;
};

}  // namespace semsuper::engine
