// extra_stage.h: the extra-sample stage (shaders/extra.comp): more samples, in
// the same frame, for the pixels accumulate listed because they lost their
// history or have little, blended into that history. Dispatched indirectly
// from the list's header, so a frame with no such pixel dispatches nothing.
#pragma once

#include <vulkan/vulkan.h>

#include <vector>

#include "render/accumulate_stage.h"
#include "render/raytrace_stage.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

namespace ag {

struct ExtraStage {
  vk::ComputePipeline pipeline;
  std::vector<VkDescriptorSet> sets;  // sets[slot * 2 + parity]: parity p blends into history [1 - p]
};

// raytrace: the stage whose scene block, ray counter and specialisation the
// extra samples share. The pipeline first, the sets once the images exist.
ExtraStage create_extra_stage(const vk::Context& ctx, const RaytraceStage& raytrace);
// list: shared.h ExtraListHeader and its entries.
void write_extra_sets(const vk::Context& ctx, ExtraStage& st, VkDescriptorPool pool,
                      const std::vector<VkBuffer>& frame_uniforms, const RaytraceStage& raytrace, const vk::Buffer& list,
                      const HistoryImages& history, const vk::Image& mask, const vk::Image& ldr);
// write_mask: also record each pixel's extra samples in the mask (frames read back).
void record_extra(VkCommandBuffer cmd, const ExtraStage& st, uint32_t slot, uint32_t parity, const vk::Buffer& list,
                  bool write_mask);
void destroy(const vk::Context& ctx, ExtraStage& st);

}  // namespace ag
