#include "render/tonemap_stage.h"

#include "shared.h"
#include "vk/check.h"
#include "vk/context.h"

namespace ag {

TonemapStage create_tonemap_stage(const vk::Context& ctx) {
  TonemapStage st;
  const std::vector<VkDescriptorType> bindings = {
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kTmBindingFrame
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kTmBindingInput
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kTmBindingOutput
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kTmBindingRaw
  };
  st.from_image = vk::create_compute_pipeline(ctx, "tonemap.comp.spv", bindings, {{gpu::kSpecTmFromRaw, 0}});
  st.from_raw = vk::create_compute_pipeline(ctx, "tonemap.comp.spv", bindings, {{gpu::kSpecTmFromRaw, 1}});
  return st;
}

void write_tonemap_sets(const vk::Context& ctx, TonemapStage& st, VkDescriptorPool pool,
                        const std::vector<VkBuffer>& frame_uniforms, const TonemapInputs& in, const vk::Image& output) {
  st.sets = vk::allocate_sets(ctx, pool, st.from_image.set_layout, uint32_t(kTonemapInputs * frame_uniforms.size()));
  for (size_t i = 0; i < st.sets.size(); ++i) {
    // The buffer inputs' sets still bind an rgba32f image (never read there).
    const uint32_t input = uint32_t(i % kTonemapInputs);
    const vk::Image* image = in.history[input >= kTonemapRaw ? 0 : input];
    const vk::Buffer* buffer = input == kTonemapDenoised ? in.denoised : in.raw[input >= kTonemapRaw ? input - kTonemapRaw : 0];
    vk::write_descriptors(ctx, st.sets[i],
                          {
                              {gpu::kTmBindingFrame, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, frame_uniforms[i / kTonemapInputs]},
                              {gpu::kTmBindingInput, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_NULL_HANDLE, image->view},
                              {gpu::kTmBindingOutput, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_NULL_HANDLE, output.view},
                              {gpu::kTmBindingRaw, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, buffer->buffer},
                          });
  }
}

void record_tonemap(VkCommandBuffer cmd, const TonemapStage& st, uint32_t slot, uint32_t input, uint32_t width,
                    uint32_t height) {
  const vk::ComputePipeline& p = input >= kTonemapRaw ? st.from_raw : st.from_image;
  vk::dispatch_2d(cmd, p, st.sets[slot * kTonemapInputs + input], width, height,
                  gpu::kTileX * gpu::kTonemapPixelsPerInvocation, gpu::kTileY);
}

void destroy(const vk::Context& ctx, TonemapStage& st) {
  vk::destroy(ctx, st.from_image);
  vk::destroy(ctx, st.from_raw);
  st.sets.clear();
}

}  // namespace ag
