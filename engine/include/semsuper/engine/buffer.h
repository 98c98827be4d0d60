// Device buffers: move-only RAII owners with typed upload and download.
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

/// A device-local storage buffer. Where device-local memory is host visible (lavapipe, UMA,
/// resizable BAR) it is mapped and written directly, and read directly where it is also host
/// cached (reads of uncached memory, a discrete GPU's BAR, crawl); elsewhere transfers go
/// through a staging buffer. Usable as storage, uniform, transfer source and destination.
class Buffer {
 public:
  Buffer() = default;
  Buffer(Context& context, VkDeviceSize size_bytes);
  ~Buffer();
  Buffer(Buffer&& other) noexcept;
  Buffer& operator=(Buffer&& other) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;

  VkBuffer handle() const { return buffer_; }
  VkDeviceSize size_bytes() const { return size_; }
  bool valid() const { return buffer_ != VK_NULL_HANDLE; }

  void upload_bytes(std::span<const std::byte> data, VkDeviceSize offset = 0);
  void download_bytes(std::span<std::byte> data, VkDeviceSize offset = 0) const;
  /// The buffer's memory as the host reads it in place (host visible, coherent and cached:
  /// lavapipe, most integrated GPUs), or nullptr. Valid while the buffer lives; what the device
  /// wrote is there once the submission that wrote it has been waited for.
  /// Also nullptr where the context's options say no (ContextOptions::read_in_place).
  const std::byte* host_view() const;
  /// The buffer's memory for the host to write in place (host visible and coherent: lavapipe,
  /// UMA, resizable BAR), or nullptr (upload_bytes then goes through a staging buffer). Valid
  /// while the buffer lives; written only while no pending submission uses the buffer.
  std::byte* host_write_view() { return static_cast<std::byte*>(mapped_); }

 private:
  void release() noexcept;
  Context* context_ = nullptr;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize size_ = 0;
  void* mapped_ = nullptr;  // non-null when the memory is host visible and coherent
  bool cached_ = false;     // mapped_ and host cached: read in place
};

/// A Buffer holding `count` elements of trivially copyable T.
template <class T>
class TypedBuffer {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  TypedBuffer() = default;
  TypedBuffer(Context& context, std::size_t count)
      : buffer_(context, static_cast<VkDeviceSize>(count * sizeof(T))), count_(count) {}
  TypedBuffer(Context& context, std::span<const T> data) : TypedBuffer(context, data.size()) {
    upload(data);
  }

  std::size_t count() const { return count_; }
  const Buffer& buffer() const { return buffer_; }
  Buffer& buffer() { return buffer_; }

  void upload(std::span<const T> data, std::size_t first = 0) {
    if (first + data.size() > count_)
      throw std::out_of_range("TypedBuffer::upload: " + std::to_string(data.size()) +
                              " elements at " + std::to_string(first) + " exceed " +
                              std::to_string(count_));
    buffer_.upload_bytes(std::as_bytes(data), first * sizeof(T));
  }
  std::vector<T> download() const {
    std::vector<T> out(count_);
    buffer_.download_bytes(std::as_writable_bytes(std::span<T>(out)));
    return out;
  }
  /// Buffer::host_view as `count_` elements; empty where the host cannot read in place.
  std::span<const T> host_view() const {
    const std::byte* p = buffer_.host_view();
    return p ? std::span<const T>(reinterpret_cast<const T*>(p), count_) : std::span<const T>();
  }
  /// Buffer::host_write_view as `count_` elements; empty where the host cannot write in place.
  std::span<T> host_write_view() {
    std::byte* p = buffer_.host_write_view();
    return p ? std::span<T>(reinterpret_cast<T*>(p), count_) : std::span<T>();
  }

 private:
  Buffer buffer_;
  std::size_t count_ = 0;
};

}  // namespace semsuper::engine
