#include "render/denoise_stage.h"

#include "shared.h"
#include "vk/barrier.h"
#include "vk/context.h"

namespace ag {
namespace {

glm::uvec2 split(VkDeviceAddress a) { return {uint32_t(a), uint32_t(a >> 32)}; }

std::vector<VkDescriptorType> bindings() {
  return {
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kDnBindingFrame
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kDnBindingHistory
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kDnBindingFeatures
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kDnBindingLdr
  };
}

}  // namespace

DenoiseStage create_denoise_stage(const vk::Context& ctx, const RenderSettings& s) {
  DenoiseStage st;
  st.passes = s.denoise_passes;
  st.feedback = s.denoise_feedback;
  st.tonemap = s.tonemap && s.fuse_tonemap;
  st.params = {s.denoise_sigma_luma, s.denoise_sigma_normal, s.denoise_sigma_depth, s.denoise_firefly_k};
  const uint32_t push = sizeof(gpu::DenoisePass);
  st.prepare = vk::create_compute_pipeline(ctx, "denoise_prepare.comp.spv", bindings(), {}, VK_NULL_HANDLE, push);
  st.variance = vk::create_compute_pipeline(ctx, "denoise_variance.comp.spv", bindings(), {}, VK_NULL_HANDLE, push);
  // Only the variants this pass count uses: the first pass (feedback), the
  // middle ones, the last; a single pass is first and last at once.
  for (uint32_t pass = 0; pass < st.passes; ++pass) {
    const uint32_t last = pass + 1 == st.passes ? 1u : 0u, fb = pass == 0 && st.feedback ? 1u : 0u;
    vk::ComputePipeline& p = st.atrous[last][fb];
    if (!p.pipeline)
      p = vk::create_compute_pipeline(ctx, "denoise_atrous.comp.spv", bindings(),
                                      {{gpu::kSpecDnLast, last},
                                       {gpu::kSpecDnFeedback, fb},
                                       {gpu::kSpecDnTonemap, last && st.tonemap ? 1u : 0u}},
                                      VK_NULL_HANDLE, push);
  }
  return st;
}

void write_denoise_sets(const vk::Context& ctx, DenoiseStage& st, VkDescriptorPool pool,
                        const std::vector<VkBuffer>& frame_uniforms, const HistoryImages& h, const vk::Image& ldr) {
  const auto image = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
  const uint32_t slots = uint32_t(frame_uniforms.size());
  st.sets = vk::allocate_sets(ctx, pool, st.prepare.set_layout, 2 * slots);
  for (uint32_t slot = 0; slot < slots; ++slot)
    for (uint32_t parity = 0; parity < 2; ++parity)
      vk::write_descriptors(ctx, st.sets[slot * 2 + parity],
                            {
                                {gpu::kDnBindingFrame, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, frame_uniforms[slot]},
                                {gpu::kDnBindingHistory, image, VK_NULL_HANDLE, h.colour[1 - parity].view},
                                {gpu::kDnBindingFeatures, image, VK_NULL_HANDLE, h.features[1 - parity].view},
                                {gpu::kDnBindingLdr, image, VK_NULL_HANDLE, ldr.view},
                            });
}

void record_denoise(const vk::Context& ctx, VkCommandBuffer cmd, const DenoiseStage& st, uint32_t slot,
                    uint32_t parity, const DenoiseBuffers& b, uint32_t width, uint32_t height) {
  constexpr auto kCompute = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
  constexpr auto kRead = VK_ACCESS_2_SHADER_STORAGE_READ_BIT, kWrite = VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT;
  const VkDescriptorSet set = st.sets[slot * 2 + parity];
  gpu::DenoisePass pc{};
  pc.guide_aux = glm::uvec4(split(b.guide.address), split(b.aux.address));
  pc.denoised = glm::uvec4(split(b.denoised.address), split(b.geometry.address));
  pc.params = st.params;
  // Dispatches one pass over invocations_x x invocations_y invocations.
  auto dispatch = [&](const vk::ComputePipeline& p, const vk::Buffer* src, const vk::Buffer& dst,
                      uint32_t invocations_x, uint32_t invocations_y) {
    pc.src_dst = glm::uvec4(split(src ? src->address : 0), split(dst.address));
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, p.pipeline);
    vkCmdPushConstants(cmd, p.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(pc), &pc);
    vk::dispatch_2d(cmd, p, set, invocations_x, invocations_y, gpu::kTileX, gpu::kTileY);
    // The next pass reads what this one wrote (at other pixels), and
    // overwrites what the pass before read: read and write after write and read.
    vk::memory_barrier(ctx, cmd, kCompute, kRead | kWrite, kCompute, kRead | kWrite);
  };
  // Prepare writes illum[0] and aux; variance illum[1] (and the output's
  // variance); a-trous pass k reads illum[(k + 1) % 2] and writes illum[k % 2],
  // the last one the output. Prepare and variance take a row of
  // kDenoisePixelsPerInvocation pixels an invocation; an a-trous invocation
  // a quad of pixels step apart (denoise_atrous.comp): blocks of 2 step x 2
  // step pixels hold step x step quads each.
  const uint32_t rows = (width + gpu::kDenoisePixelsPerInvocation - 1) / gpu::kDenoisePixelsPerInvocation;
  dispatch(st.prepare, nullptr, b.illum[0], rows, height);
  dispatch(st.variance, &b.illum[0], b.illum[1], rows, height);
  for (uint32_t k = 0; k < st.passes; ++k) {
    const bool last = k + 1 == st.passes, fb = k == 0 && st.feedback;
    const uint32_t s = 1u << k;
    pc.step = s;
    pc.pass = k;
    dispatch(st.atrous[last][fb], &b.illum[(k + 1) % 2], b.illum[k % 2], (width + 2 * s - 1) / (2 * s) * s,
             (height + 2 * s - 1) / (2 * s) * s);
  }
}

void destroy(const vk::Context& ctx, DenoiseStage& st) {
  vk::destroy(ctx, st.prepare);
  vk::destroy(ctx, st.variance);
  for (auto& row : st.atrous)
    for (auto& p : row) vk::destroy(ctx, p);
  st.sets.clear();
}

}  // namespace ag
