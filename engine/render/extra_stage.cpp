#include "render/extra_stage.h"

#include "shared.h"
#include "vk/context.h"

namespace ag {

namespace {

std::vector<VkDescriptorType> extra_bindings() {
  std::vector<VkDescriptorType> bindings = {
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kRtBindingFrame
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kRtBindingScene
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kExBindingList
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kExBindingHistory
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kExBindingMask
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kRtBindingRayCount
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kExBindingLdr
  };
  return bindings;
}

}  // namespace

ExtraStage create_extra_stage(const vk::Context& ctx, const RaytraceStage& raytrace) {
  ExtraStage st;
  st.pipeline = vk::create_compute_pipeline(ctx, "extra.comp.spv", extra_bindings(), raytrace.spec, VK_NULL_HANDLE,
                                            sizeof(uint32_t));
  return st;
}

void write_extra_sets(const vk::Context& ctx, ExtraStage& st, VkDescriptorPool pool,
                      const std::vector<VkBuffer>& frame_uniforms, const RaytraceStage& raytrace, const vk::Buffer& list,
                      const HistoryImages& history, const vk::Image& mask, const vk::Image& ldr) {
  const uint32_t slots = uint32_t(frame_uniforms.size());
  st.sets = vk::allocate_sets(ctx, pool, st.pipeline.set_layout, 2 * slots);
  const auto image = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, buffer = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
  for (uint32_t slot = 0; slot < slots; ++slot)
    for (uint32_t parity = 0; parity < 2; ++parity) {
      std::vector<vk::DescriptorWrite> writes = {
          {gpu::kRtBindingFrame, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, frame_uniforms[slot]},
          {gpu::kRtBindingScene, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, raytrace.scene.block.buffer},
          {gpu::kExBindingList, buffer, list.buffer},
          {gpu::kExBindingHistory, image, VK_NULL_HANDLE, history.colour[1 - parity].view},
          {gpu::kRtBindingRayCount, buffer, raytrace.ray_count.buffer},
          {gpu::kExBindingMask, image, VK_NULL_HANDLE, mask.view},
          {gpu::kExBindingLdr, image, VK_NULL_HANDLE, ldr.view},
      };
      vk::write_descriptors(ctx, st.sets[slot * 2 + parity], writes);
    }
}

void record_extra(VkCommandBuffer cmd, const ExtraStage& st, uint32_t slot, uint32_t parity, const vk::Buffer& list,
                  bool write_mask) {
  const uint32_t push = write_mask ? 1u : 0u;
  vkCmdPushConstants(cmd, st.pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(push), &push);
  // The group count is the list header's first three words, which accumulate wrote.
  vk::dispatch_indirect(cmd, st.pipeline, st.sets[slot * 2 + parity], list.buffer, 0);
}

void destroy(const vk::Context& ctx, ExtraStage& st) {
  vk::destroy(ctx, st.pipeline);
  st.sets.clear();
}

}  // namespace ag
