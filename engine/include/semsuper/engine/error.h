// Errors raised by the Vulkan compute layer.
#pragma once
#include <vulkan/vulkan.h>

#include <stdexcept>
#include <string>

namespace semsuper::engine {

/// Name of a VkResult ("VK_ERROR_OUT_OF_DEVICE_MEMORY"); "VkResult(unknown)" for other codes.
const char* vk_result_name(VkResult result);

/// A Vulkan call failed. Carries the result code and the failing call.
class VulkanError : public std::runtime_error {
 public:
  VulkanError(VkResult result, std::string call);
  VkResult result() const noexcept { return result_; }
  const std::string& call() const noexcept { return call_; }

 private:
  VkResult result_;
  std::string call_;
};

/// No usable Vulkan device (no loader, no driver, or none matching the request). The message
/// is one line that says what is missing and what to install.
class NoDeviceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Throws VulkanError when `result` is not VK_SUCCESS.
inline void check(VkResult result, const char* call) {
  if (result != VK_SUCCESS) throw VulkanError(result, call);
}

}  // namespace semsuper::engine

/// Calls a Vulkan function and throws VulkanError naming the call when it fails.
#define SEMSUPER_VK(expr) ::semsuper::engine::check((expr), #expr)
