#include "vk/barrier.h"

#include <stdexcept>

#include "vk/context.h"

namespace ag::vk {

void image_barriers(const Context& ctx, VkCommandBuffer cmd, const ImageBarrier* barriers, uint32_t count) {
  // A fixed array: this runs every frame and should not allocate. Checked in
  // release builds too: an overflow would write past the stack array.
  constexpr uint32_t kMax = 32;
  if (count > kMax) throw std::logic_error("image_barriers: more than 32 barriers in one call");
  VkImageMemoryBarrier2 b[kMax];
  for (uint32_t i = 0; i < count; ++i) {
    b[i] = VkImageMemoryBarrier2{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
    b[i].srcStageMask = barriers[i].src_stage;
    b[i].srcAccessMask = barriers[i].src_access;
    b[i].dstStageMask = barriers[i].dst_stage;
    b[i].dstAccessMask = barriers[i].dst_access;
    b[i].oldLayout = barriers[i].old_layout;
    b[i].newLayout = barriers[i].new_layout;
    b[i].srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b[i].dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b[i].image = barriers[i].image;
    b[i].subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
  }
  VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  dep.imageMemoryBarrierCount = count;
  dep.pImageMemoryBarriers = b;
  ctx.cmd_pipeline_barrier2(cmd, &dep);
}

void memory_barrier(const Context& ctx, VkCommandBuffer cmd, VkPipelineStageFlags2 src_stage,
                    VkAccessFlags2 src_access, VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access) {
  VkMemoryBarrier2 b{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
  b.srcStageMask = src_stage;
  b.srcAccessMask = src_access;
  b.dstStageMask = dst_stage;
  b.dstAccessMask = dst_access;
  VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  dep.memoryBarrierCount = 1;
  dep.pMemoryBarriers = &b;
  ctx.cmd_pipeline_barrier2(cmd, &dep);
}

}  // namespace ag::vk
