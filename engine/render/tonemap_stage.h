// tonemap_stage.h: exposure and the sRGB transfer function, rgba32f -> rgba8.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <vector>

#include "vk/pipeline.h"
#include "vk/resources.h"

namespace ag {

struct TonemapStage {
  vk::ComputePipeline pipeline;
  std::vector<VkDescriptorSet> sets;  // sets[slot * 2 + parity]: input inputs[parity]
};

// inputs[parity]: the image tonemapped on frames of that history parity (the
// accumulated colour, or the raw colour twice without accumulation).
TonemapStage create_tonemap_stage(const vk::Context& ctx, VkDescriptorPool pool,
                                  const std::vector<VkBuffer>& frame_uniforms,
                                  const std::array<const vk::Image*, 2>& inputs, const vk::Image& output);
void record_tonemap(VkCommandBuffer cmd, const TonemapStage& st, uint32_t slot, uint32_t parity, uint32_t width,
                    uint32_t height);
void destroy(const vk::Context& ctx, TonemapStage& st);

}  // namespace ag
