// timer.h: GPU timestamp queries around each stage of a frame.
#pragma once

#include <vulkan/vulkan.h>

#include <vector>

namespace ag::vk {

class Context;

// One query pool per frame slot: a begin and an end timestamp per stage.
struct StageTimer {
  VkQueryPool pool = VK_NULL_HANDLE;
  uint32_t stages = 0;
};

StageTimer create_stage_timer(const Context& ctx, uint32_t stages);
void destroy(const Context& ctx, StageTimer& t);

// Recorded at the start of a frame's command buffer (queries must be reset before reuse).
void reset(const Context& ctx, VkCommandBuffer cmd, const StageTimer& t);
void begin_stage(const Context& ctx, VkCommandBuffer cmd, const StageTimer& t, uint32_t stage);
void end_stage(const Context& ctx, VkCommandBuffer cmd, const StageTimer& t, uint32_t stage);

// After the frame's fence: milliseconds per stage; negative where not available
// (no timestamp support, or the stage was not recorded this frame).
std::vector<double> read_ms(const Context& ctx, const StageTimer& t, const std::vector<bool>& recorded);

}  // namespace ag::vk
