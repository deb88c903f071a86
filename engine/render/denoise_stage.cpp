#include "render/denoise_stage.h"

#include "shared.h"
#include "vk/barrier.h"
#include "vk/context.h"

namespace ag {
namespace {

glm::uvec2 split(VkDeviceAddress a) { return {uint32_t(a), uint32_t(a >> 32)}; }

// Which specialisation a-trous pass k takes (DenoiseStage::atrous[last][feedback]):
// the last multiplies the albedo back, the first may feed back. At half
// resolution no a-trous pass is the last (the up pass is), and there is no
// feedback (the history is the image's, not the coarse grid's).
struct AtrousVariant {
  uint32_t last, feedback;
};
AtrousVariant atrous_variant(const DenoiseStage& st, uint32_t k) {
  return {k + 1 == st.passes && !st.half ? 1u : 0u, k == 0 && st.feedback && !st.half ? 1u : 0u};
}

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
  st.half = s.denoise_half;
  st.tonemap = s.tonemap && s.fuse_tonemap;
  st.params = {s.denoise_sigma_luma, s.denoise_sigma_normal, s.denoise_sigma_depth, s.denoise_firefly_k};
  const uint32_t push = sizeof(gpu::DenoisePass);
  st.prepare = vk::create_compute_pipeline(ctx, "denoise_prepare.comp.spv", bindings(), {}, VK_NULL_HANDLE, push);
  st.variance = vk::create_compute_pipeline(ctx, "denoise_variance.comp.spv", bindings(), {}, VK_NULL_HANDLE, push);
  const uint32_t tonemap = st.tonemap ? 1u : 0u;
  if (st.half) {
    st.down = vk::create_compute_pipeline(ctx, "denoise_down.comp.spv", bindings(), {}, VK_NULL_HANDLE, push);
    st.up = vk::create_compute_pipeline(ctx, "denoise_up.comp.spv", bindings(), {{gpu::kSpecDnTonemap, tonemap}},
                                        VK_NULL_HANDLE, push);
  }
  // Only the variants this pass count uses: the first pass (feedback), the
  // middle ones, the last; a single pass is first and last at once.
  for (uint32_t pass = 0; pass < st.passes; ++pass) {
    const AtrousVariant v = atrous_variant(st, pass);
    vk::ComputePipeline& p = st.atrous[v.last][v.feedback];
    if (!p.pipeline)
      p = vk::create_compute_pipeline(ctx, "denoise_atrous.comp.spv", bindings(),
                                      {{gpu::kSpecDnLast, v.last},
                                       {gpu::kSpecDnFeedback, v.feedback},
                                       {gpu::kSpecDnTonemap, v.last ? tonemap : 0u}},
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
  // The a-trous passes' grid: the image, or at half resolution its 2x2 blocks.
  const uint32_t grid_w = denoise_grid(width, st.half), grid_h = denoise_grid(height, st.half);
  pc.grid = st.half ? glm::uvec4(split(b.coarse_geometry.address), split(b.coarse_aux.address))
                    : glm::uvec4(split(b.geometry.address), split(b.aux.address));
  pc.half_res = glm::uvec4(split(b.coarse_before.address), split(b.illum[1].address));
  // Dispatches one pass on a grid_x x grid_y grid over invocations_x x invocations_y invocations.
  auto dispatch = [&](const vk::ComputePipeline& p, const vk::Buffer* src, const vk::Buffer& dst, uint32_t grid_x,
                      uint32_t grid_y, uint32_t invocations_x, uint32_t invocations_y) {
    pc.src_dst = glm::uvec4(split(src ? src->address : 0), split(dst.address));
    pc.width = grid_x;
    pc.height = grid_y;
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, p.pipeline);
    vkCmdPushConstants(cmd, p.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(pc), &pc);
    vk::dispatch_2d(cmd, p, set, invocations_x, invocations_y, gpu::kTileX, gpu::kTileY);
    // The next pass reads what this one wrote (at other pixels), and
    // overwrites what the pass before read: read and write after write and read.
    vk::memory_barrier(ctx, cmd, kCompute, kRead | kWrite, kCompute, kRead | kWrite);
  };
  // Prepare writes illum[0] and aux; variance illum[1] (and the output's
  // variance); a-trous pass k reads illum[(k + 1) % 2] and writes illum[k % 2],
  // the last one the output. Prepare, variance and up take a row of
  // kDenoisePixelsPerInvocation pixels an invocation; down one coarse pixel;
  // an a-trous invocation a quad of pixels step apart (denoise_atrous.comp):
  // blocks of 2 step x 2 step pixels hold step x step quads each. At half
  // resolution down reads illum[1] and writes coarse_before, the a-trous
  // passes ping-pong between coarse_illum[0] and [1] from it, and up reads
  // their last output, coarse_before and illum[1], and writes the output.
  const uint32_t rows = (width + gpu::kDenoisePixelsPerInvocation - 1) / gpu::kDenoisePixelsPerInvocation;
  dispatch(st.prepare, nullptr, b.illum[0], width, height, rows, height);
  dispatch(st.variance, &b.illum[0], b.illum[1], width, height, rows, height);
  if (st.half) dispatch(st.down, &b.illum[1], b.coarse_before, grid_w, grid_h, grid_w, grid_h);
  const vk::Buffer* src = st.half ? &b.coarse_before : &b.illum[1];
  for (uint32_t k = 0; k < st.passes; ++k) {
    const AtrousVariant v = atrous_variant(st, k);
    const uint32_t s = 1u << k;
    pc.step = s;
    pc.pass = k;
    const vk::Buffer& dst = st.half ? b.coarse_illum[k % 2] : b.illum[k % 2];
    dispatch(st.atrous[v.last][v.feedback], src, dst, grid_w, grid_h, (grid_w + 2 * s - 1) / (2 * s) * s,
             (grid_h + 2 * s - 1) / (2 * s) * s);
    src = &dst;
  }
  if (st.half) dispatch(st.up, src, b.denoised, width, height, rows, height);
}

void destroy(const vk::Context& ctx, DenoiseStage& st) {
  vk::destroy(ctx, st.prepare);
  vk::destroy(ctx, st.variance);
  vk::destroy(ctx, st.down);
  vk::destroy(ctx, st.up);
  for (auto& row : st.atrous)
    for (auto& p : row) vk::destroy(ctx, p);
  st.sets.clear();
}

}  // namespace ag
