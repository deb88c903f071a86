#include "vk/check.h"

#include <string>

#include "util/error.h"

namespace ag::vk {

const char* result_name(VkResult r) {
  switch (r) {
#define AG_CASE(x) \
  case x:          \
    return #x;
    AG_CASE(VK_SUCCESS)
    AG_CASE(VK_NOT_READY)
    AG_CASE(VK_TIMEOUT)
    AG_CASE(VK_EVENT_SET)
    AG_CASE(VK_EVENT_RESET)
    AG_CASE(VK_INCOMPLETE)
    AG_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    AG_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    AG_CASE(VK_ERROR_INITIALIZATION_FAILED)
    AG_CASE(VK_ERROR_DEVICE_LOST)
    AG_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    AG_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    AG_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    AG_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    AG_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    AG_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    AG_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    AG_CASE(VK_ERROR_FRAGMENTED_POOL)
    AG_CASE(VK_ERROR_UNKNOWN)
    AG_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
    AG_CASE(VK_ERROR_INVALID_EXTERNAL_HANDLE)
    AG_CASE(VK_ERROR_FRAGMENTATION)
    AG_CASE(VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS)
    AG_CASE(VK_PIPELINE_COMPILE_REQUIRED)
    AG_CASE(VK_ERROR_SURFACE_LOST_KHR)
    AG_CASE(VK_ERROR_NATIVE_WINDOW_IN_USE_KHR)
    AG_CASE(VK_SUBOPTIMAL_KHR)
    AG_CASE(VK_ERROR_OUT_OF_DATE_KHR)
    AG_CASE(VK_ERROR_INCOMPATIBLE_DISPLAY_KHR)
    AG_CASE(VK_ERROR_VALIDATION_FAILED_EXT)
#undef AG_CASE
    default:
      return "VkResult(unknown)";
  }
}

void fail(VkResult r, const char* call, const char* file, int line) {
  const std::string what = std::string(file) + ":" + std::to_string(line) + ": " + call + " failed with " +
                           result_name(r) + " (" + std::to_string(r) + ")";
  if (r == VK_ERROR_DEVICE_LOST || r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
    throw TransientError(what);
  throw VulkanError(what);
}

void fail_while(VkResult r, const std::string& doing) {
  const std::string code = std::string(" (") + result_name(r) + ")";
  if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY) throw TransientError("out of device memory " + doing + code);
  if (r == VK_ERROR_OUT_OF_HOST_MEMORY) throw TransientError("out of host memory " + doing + code);
  if (r == VK_ERROR_DEVICE_LOST) throw TransientError("the device was lost " + doing + code);
  throw VulkanError(doing + " failed" + code);
}

}  // namespace ag::vk
