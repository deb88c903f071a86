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
  std::vector<VkDescriptorSet> sets;  // sets[slot * kTonemapInputs + input]
};

// The images a frame may tonemap: the accumulated colour of parity 0 and 1,
// and the raw colour (no accumulation this frame).
constexpr uint32_t kTonemapInputs = 3;
TonemapStage create_tonemap_stage(const vk::Context& ctx, VkDescriptorPool pool,
                                  const std::vector<VkBuffer>& frame_uniforms,
                                  const std::array<const vk::Image*, kTonemapInputs>& inputs, const vk::Image& output);
void record_tonemap(VkCommandBuffer cmd, const TonemapStage& st, uint32_t slot, uint32_t input, uint32_t width,
                    uint32_t height);
void destroy(const vk::Context& ctx, TonemapStage& st);

}  // namespace ag
