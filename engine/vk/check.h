// check.h: VK_CHECK stays on in release builds. A failed call throws a
// VulkanError naming the file, line, the call and the VkResult.
#pragma once

#include <vulkan/vulkan.h>

namespace ag::vk {

const char* result_name(VkResult r);
[[noreturn]] void fail(VkResult r, const char* call, const char* file, int line);

}  // namespace ag::vk

#define VK_CHECK(call)                                                   \
  do {                                                                   \
    VkResult ag_vk_result_ = (call);                                     \
    if (ag_vk_result_ != VK_SUCCESS)                                     \
      ::ag::vk::fail(ag_vk_result_, #call, __FILE__, __LINE__);          \
  } while (0)
