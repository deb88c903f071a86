// denoise_stage.h: the denoise stage (shaders/denoise_*.comp, docs/denoise.md):
// spatiotemporal variance-guided filtering of the accumulated colour, after
// accumulate and the extra stage, before tonemap. Its passes are dispatches
// with a barrier after each: prepare, variance, then the a-trous passes (at
// half resolution between a down and an up pass). The
// frame-local data between them lives in buffers the shaders read through
// their addresses; the history's albedo and moment (which accumulate keeps
// beside the colour) stay in images.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <vector>

#include "render/accumulate_stage.h"
#include "render/settings.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

namespace ag {

// The stage's frame-local buffers, one element a pixel (1-element stand-ins
// when the stage is off; the guide is the raytrace stage's output).
struct DenoiseBuffers {
  vk::Buffer guide;     // uvec4, shared.h kRtBindingGuide: albedo, normal, depth of what sample 0 shows
  vk::Buffer aux;       // uvec4: the depth gradient, the albedo divided by, the history length
  vk::Buffer geometry;  // vec4: the guide's normal (xyz) and depth (w), unpacked for the a-trous taps
  std::array<vk::Buffer, 2> illum;  // vec4 ping-pong: rgb illumination, a the variance of its luma
  vk::Buffer denoised;  // vec4: rgb the output, a the variance the filter started from
  // At half resolution, on the grid of 2x2 blocks (1-element stand-ins at full
  // resolution): the down pass's illumination (kept for the up pass's detail),
  // the a-trous ping-pong, and the blocks' geometry and aux.
  vk::Buffer coarse_before;
  std::array<vk::Buffer, 2> coarse_illum;
  vk::Buffer coarse_geometry, coarse_aux;
};

// The a-trous passes' grid along an axis of n pixels: the image's, or at half
// resolution its 2x2 blocks' (a last block of one pixel where n is odd).
// denoise_up.comp derives the same from the image's size.
inline uint32_t denoise_grid(uint32_t n, bool half) { return half ? (n + 1) / 2 : n; }

struct DenoiseStage {
  vk::ComputePipeline prepare, variance;
  vk::ComputePipeline down, up;  // at half resolution only
  // atrous[last][feedback]: the a-trous pass, specialised (shared.h kSpecDn*).
  std::array<std::array<vk::ComputePipeline, 2>, 2> atrous;
  std::vector<VkDescriptorSet> sets;  // sets[slot * 2 + parity]: parity p filters history [1 - p]
  uint32_t passes = 0;
  bool feedback = false;
  bool half = false;  // RenderSettings::denoise_half
  // The last pass also tonemaps into the rgba8 image (shared.h kSpecDnTonemap):
  // a frame that denoises records no tonemap dispatch.
  bool tonemap = false;
  glm::vec4 params{};  // shared.h DenoisePass::params
};

DenoiseStage create_denoise_stage(const vk::Context& ctx, const RenderSettings& s);
void write_denoise_sets(const vk::Context& ctx, DenoiseStage& st, VkDescriptorPool pool,
                        const std::vector<VkBuffer>& frame_uniforms, const HistoryImages& history, const vk::Image& ldr);
// Records every pass, with the barrier after each; the last pass's output
// (DenoiseBuffers::denoised) is made visible to the caller's next barrier.
void record_denoise(const vk::Context& ctx, VkCommandBuffer cmd, const DenoiseStage& st, uint32_t slot,
                    uint32_t parity, const DenoiseBuffers& buffers, uint32_t width, uint32_t height);
void destroy(const vk::Context& ctx, DenoiseStage& st);

}  // namespace ag
