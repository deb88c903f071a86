// check.h: VK_CHECK stays on in release builds. A failed call throws a
// VulkanError naming the file, line, the call and the VkResult.
#pragma once

#include <vulkan/vulkan.h>

#include <string>

namespace ag::vk {

const char* result_name(VkResult r);
[[noreturn]] void fail(VkResult r, const char* call, const char* file, int line);
// For calls whose failure a user or a scheduler acts on (allocations, submits,
// waits): the message says what was being done, "out of device memory
// allocating the history colour (1920x1080 rgba32f, 31.6 MiB)". Out of memory
// and a lost device throw TransientError (exit 75), the rest VulkanError.
[[noreturn]] void fail_while(VkResult r, const std::string& doing);

}  // namespace ag::vk

#define VK_CHECK(call)                                                   \
  do {                                                                   \
    VkResult ag_vk_result_ = (call);                                     \
    if (ag_vk_result_ != VK_SUCCESS)                                     \
      ::ag::vk::fail(ag_vk_result_, #call, __FILE__, __LINE__);          \
  } while (0)
