// tonemap_stage.h: exposure and the sRGB transfer function, rgba32f -> rgba8.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <vector>

#include "vk/pipeline.h"
#include "vk/resources.h"

namespace ag {

struct TonemapStage {
  vk::ComputePipeline from_image, from_raw;  // one layout; shared.h kSpecTmFromRaw
  std::vector<VkDescriptorSet> sets;         // sets[slot * kTonemapInputs + input]
};

// What a frame may tonemap: the accumulated colour of parity 0 and 1 (input 0
// and 1), the raw colour of parity 0 and 1 (kTonemapRaw + parity: no
// accumulation this frame) and the denoised colour (kTonemapDenoised, a
// buffer like the raw colour).
constexpr uint32_t kTonemapInputs = 5;
constexpr uint32_t kTonemapRaw = 2;
constexpr uint32_t kTonemapDenoised = 4;
struct TonemapInputs {
  std::array<const vk::Image*, 2> history;  // rgba32f; without accumulation any rgba32f image (never read)
  std::array<const vk::Buffer*, 2> raw;     // by parity, as history
  const vk::Buffer* denoised;  // a stand-in without the denoise stage (never read)
};
// The pipelines first, the sets once the images exist.
TonemapStage create_tonemap_stage(const vk::Context& ctx);
void write_tonemap_sets(const vk::Context& ctx, TonemapStage& st, VkDescriptorPool pool,
                        const std::vector<VkBuffer>& frame_uniforms, const TonemapInputs& in, const vk::Image& output);
void record_tonemap(VkCommandBuffer cmd, const TonemapStage& st, uint32_t slot, uint32_t input, uint32_t width,
                    uint32_t height);
void destroy(const vk::Context& ctx, TonemapStage& st);

}  // namespace ag
