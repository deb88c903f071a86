// tonemap_stage.h: exposure and the sRGB transfer function, rgba32f -> rgba8.
#pragma once

#include <vulkan/vulkan.h>

#include <vector>

#include "vk/pipeline.h"
#include "vk/resources.h"

namespace ag {

struct TonemapStage {
  vk::ComputePipeline pipeline;
  std::vector<VkDescriptorSet> sets;  // one per frame slot
};

TonemapStage create_tonemap_stage(const vk::Context& ctx, VkDescriptorPool pool,
                                  const std::vector<VkBuffer>& frame_uniforms, const vk::Image& input,
                                  const vk::Image& output);
void record_tonemap(VkCommandBuffer cmd, const TonemapStage& st, uint32_t slot, uint32_t width, uint32_t height);
void destroy(const vk::Context& ctx, TonemapStage& st);

}  // namespace ag
