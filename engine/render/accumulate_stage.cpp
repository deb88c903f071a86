#include "render/accumulate_stage.h"

#include "shared.h"
#include "vk/context.h"

namespace ag {

AccumulateStage create_accumulate_stage(const vk::Context& ctx, const AccumulateVariant& in) {
  AccumulateStage st;
  const auto image = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
  std::vector<VkDescriptorType> bindings = {
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kAcBindingFrame
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // the raw colour and distance
      image,                              // history in
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // the previous frame's raw colour
      image,                              // history out
      image,                              // the previous frame's targets
      image,                              // mask
      image, image,                       // debug colour, debug distance
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kAcBindingScene
      image, image,                       // target, chain
      image,                              // the previous frame's chains
      image,                              // debug position
      image, image,                       // short history in, out
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kAcBindingExtraList
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kAcBindingGuide
      image, image,                       // features in, out
      image,                              // kAcBindingLdr
  };
  for (uint32_t v = 0; v < 3; ++v) {
    if (v == kAccumWithDebug && !in.debug) break;
    const uint32_t mask = v >= kAccumWithMask ? 1u : 0u, dbg = v == kAccumWithDebug ? 1u : 0u;
    const uint32_t chain = in.chain ? 1u : 0u;
    auto create = [&](uint32_t m) {
      return vk::create_compute_pipeline(ctx, "accumulate.comp.spv", bindings,
                                         {{gpu::kSpecAccumMode, m},
                                          {gpu::kSpecAccumDebug, dbg},
                                          {gpu::kSpecAccumMask, mask},
                                          {gpu::kSpecAccumChain, chain},
                                          {gpu::kSpecAccumColour, in.colour_tests},
                                          {gpu::kSpecAccumExtra, in.extra && m == gpu::kAccumReproject ? 1u : 0u},
                                          {gpu::kSpecAccumLargeScene, in.large_scene ? 1u : 0u},
                                          {gpu::kSpecAccumDenoise, in.denoise ? 1u : 0u}});
    };
    st.plain[v] = create(gpu::kAccumPlain);
    if (in.mode == gpu::kAccumReproject) st.reproject[v] = create(gpu::kAccumReproject);
  }
  return st;
}

void write_accumulate_sets(const vk::Context& ctx, AccumulateStage& st, VkDescriptorPool pool,
                           const std::vector<VkBuffer>& frame_uniforms, const AccumulateInputs& in) {
  const auto image = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;

  const uint32_t slots = uint32_t(frame_uniforms.size());
  st.sets = vk::allocate_sets(ctx, pool, st.plain[0].set_layout, 2 * slots);
  for (uint32_t slot = 0; slot < slots; ++slot)
    for (uint32_t parity = 0; parity < 2; ++parity) {
      const HistoryImages& h = *in.history;
      std::vector<vk::DescriptorWrite> writes = {
          {gpu::kAcBindingFrame, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, frame_uniforms[slot]},
          // Parity p: raytrace wrote copy p of its outputs this frame, copy 1 - p the frame before.
          {gpu::kAcBindingColour, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, in.raw[parity]->buffer},
          {gpu::kAcBindingHistIn, image, VK_NULL_HANDLE, h.colour[parity].view},
          {gpu::kAcBindingPrevColour, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, in.raw[1 - parity]->buffer},
          {gpu::kAcBindingHistOut, image, VK_NULL_HANDLE, h.colour[1 - parity].view},
          {gpu::kAcBindingPrevTarget, image, VK_NULL_HANDLE, in.target[1 - parity]->view},
          {gpu::kAcBindingMask, image, VK_NULL_HANDLE, in.mask->view},
          {gpu::kAcBindingDebugColour, image, VK_NULL_HANDLE, in.debug_colour->view},
          {gpu::kAcBindingDebugDist, image, VK_NULL_HANDLE, in.debug_distance->view},
          {gpu::kAcBindingScene, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, in.scene->block.buffer},
          {gpu::kAcBindingTarget, image, VK_NULL_HANDLE, in.target[parity]->view},
          {gpu::kAcBindingChain, image, VK_NULL_HANDLE, in.chain_image[parity]->view},
          {gpu::kAcBindingPrevChain, image, VK_NULL_HANDLE, in.chain_image[1 - parity]->view},
          {gpu::kAcBindingDebugPos, image, VK_NULL_HANDLE, in.debug_position->view},
          {gpu::kAcBindingFastIn, image, VK_NULL_HANDLE, h.fast[parity].view},
          {gpu::kAcBindingFastOut, image, VK_NULL_HANDLE, h.fast[1 - parity].view},
          {gpu::kAcBindingExtraList, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, in.extra_list->buffer},
          {gpu::kAcBindingGuide, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, in.guide->buffer},
          {gpu::kAcBindingFeaturesIn, image, VK_NULL_HANDLE, h.features[parity].view},
          {gpu::kAcBindingFeaturesOut, image, VK_NULL_HANDLE, h.features[1 - parity].view},
          {gpu::kAcBindingLdr, image, VK_NULL_HANDLE, in.ldr->view},
      };
      vk::write_descriptors(ctx, st.sets[slot * 2 + parity], writes);
    }
}

void record_accumulate(VkCommandBuffer cmd, const AccumulateStage& st, uint32_t slot, uint32_t parity, bool still,
                       AccumulateOutputs outputs, uint32_t width, uint32_t height) {
  uint32_t v = outputs;
  if (!st.plain[v].pipeline) v = kAccumWithMask;  // no debug variant: the debug images are stand-ins
  const vk::ComputePipeline& p = (still || !st.reproject[v].pipeline) ? st.plain[v] : st.reproject[v];
  // Each invocation covers kAccumPixelsPerInvocation pixels of a row.
  vk::dispatch_2d(cmd, p, st.sets[slot * 2 + parity], width, height, gpu::kTileX * gpu::kAccumPixelsPerInvocation,
                  gpu::kTileY);
}

void destroy(const vk::Context& ctx, AccumulateStage& st) {
  // The pipelines were created with identical layouts; each owns its own.
  for (auto& p : st.reproject) vk::destroy(ctx, p);
  for (auto& p : st.plain) vk::destroy(ctx, p);
  st.sets.clear();
}

}  // namespace ag
