#include "render/tonemap_stage.h"

#include "shared.h"
#include "vk/check.h"
#include "vk/context.h"

namespace ag {

TonemapStage create_tonemap_stage(const vk::Context& ctx, VkDescriptorPool pool,
                                  const std::vector<VkBuffer>& frame_uniforms,
                                  const std::array<const vk::Image*, kTonemapInputs>& inputs, const vk::Image& output) {
  TonemapStage st;
  const std::vector<VkDescriptorType> bindings = {
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kTmBindingFrame
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kTmBindingInput
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kTmBindingOutput
  };
  st.pipeline = vk::create_compute_pipeline(ctx, "tonemap.comp.spv", bindings, {});
  st.sets = vk::allocate_sets(ctx, pool, st.pipeline.set_layout, uint32_t(kTonemapInputs * frame_uniforms.size()));
  for (size_t i = 0; i < st.sets.size(); ++i) {
    vk::write_descriptors(ctx, st.sets[i],
                          {
                              {gpu::kTmBindingFrame, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, frame_uniforms[i / kTonemapInputs]},
                              {gpu::kTmBindingInput, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_NULL_HANDLE,
                               inputs[i % kTonemapInputs]->view},
                              {gpu::kTmBindingOutput, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_NULL_HANDLE, output.view},
                          });
  }
  return st;
}

void record_tonemap(VkCommandBuffer cmd, const TonemapStage& st, uint32_t slot, uint32_t input, uint32_t width,
                    uint32_t height) {
  vk::dispatch_2d(cmd, st.pipeline, st.sets[slot * kTonemapInputs + input], width, height,
                  gpu::kTileX * gpu::kTonemapPixelsPerInvocation, gpu::kTileY);
}

void destroy(const vk::Context& ctx, TonemapStage& st) {
  vk::destroy(ctx, st.pipeline);
  st.sets.clear();
}

}  // namespace ag
