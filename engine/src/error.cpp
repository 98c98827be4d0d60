#include "semsuper/engine/error.h"

#include <string>

namespace semsuper::engine {

const char* vk_result_name(VkResult result) {
  switch (result) {
#define SS_CASE(name) \
  case name:          \
    return #name;
    SS_CASE(VK_SUCCESS)
    SS_CASE(VK_NOT_READY)
    SS_CASE(VK_TIMEOUT)
    SS_CASE(VK_EVENT_SET)
    SS_CASE(VK_EVENT_RESET)
    SS_CASE(VK_INCOMPLETE)
    SS_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    SS_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    SS_CASE(VK_ERROR_INITIALIZATION_FAILED)
    SS_CASE(VK_ERROR_DEVICE_LOST)
    SS_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    SS_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    SS_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    SS_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    SS_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    SS_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    SS_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    SS_CASE(VK_ERROR_FRAGMENTED_POOL)
    SS_CASE(VK_ERROR_UNKNOWN)
    SS_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
    SS_CASE(VK_ERROR_INVALID_EXTERNAL_HANDLE)
    SS_CASE(VK_ERROR_FRAGMENTATION)
    SS_CASE(VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS)
    SS_CASE(VK_PIPELINE_COMPILE_REQUIRED)
    SS_CASE(VK_ERROR_VALIDATION_FAILED_EXT)
    SS_CASE(VK_ERROR_INVALID_SHADER_NV)
#undef SS_CASE
    default:
      return "VkResult(unknown)";
  }
}

namespace {
std::string result_text(VkResult result) {
  const std::string name = vk_result_name(result);
  return name == "VkResult(unknown)" ? "VkResult(" + std::to_string(static_cast<int>(result)) + ")"
                                     : name;
}
}  // namespace

VulkanError::VulkanError(VkResult result, std::string call)
    : std::runtime_error(call + " failed: " + result_text(result)),
      result_(result),
      call_(std::move(call)) {}

}  // namespace semsuper::engine
