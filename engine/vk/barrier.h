// barrier.h: a thin helper over vkCmdPipelineBarrier2 that takes every field,
// so each dependency is spelled out at the point where it exists.
#pragma once

#include <vulkan/vulkan.h>

namespace ag::vk {

class Context;

struct ImageBarrier {
  VkImage image;
  VkPipelineStageFlags2 src_stage;
  VkAccessFlags2 src_access;
  VkPipelineStageFlags2 dst_stage;
  VkAccessFlags2 dst_access;
  VkImageLayout old_layout;
  VkImageLayout new_layout;
};

void image_barriers(const Context& ctx, VkCommandBuffer cmd, const ImageBarrier* barriers, uint32_t count);

inline void image_barrier(const Context& ctx, VkCommandBuffer cmd, const ImageBarrier& b) {
  image_barriers(ctx, cmd, &b, 1);
}

// A global memory dependency (for buffers, which carry no layout).
void memory_barrier(const Context& ctx, VkCommandBuffer cmd, VkPipelineStageFlags2 src_stage,
                    VkAccessFlags2 src_access, VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access);

}  // namespace ag::vk
