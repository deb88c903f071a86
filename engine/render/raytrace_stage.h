// raytrace_stage.h: the path-tracing compute pipeline, specialised to the
// scene's sizes, its descriptor sets (one per frame slot) and its dispatch.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <glm/glm.hpp>
#include <vector>

#include "render/scene_buffers.h"
#include "render/settings.h"
#include "scene/scene.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

namespace ag {

struct RaytraceStage {
  vk::ComputePipeline pipeline;
  // With a trace fraction below 1 (and accumulation): the geometry pass for
  // the pixels not traced (shared.h kSpecGeometryOnly); its set layout is
  // defined like pipeline's, so it binds the same sets.
  vk::ComputePipeline geometry;
  SceneBuffers scene;                     // written once
  vk::Buffer ray_count;                   // shared.h kRayCount*: rays cast since creation (with count_rays)
  // The frame's spp as passes of equal size (shared.h kLoopBudgetPerPass).
  uint32_t samples_per_pass = 1, passes = 1;
  // Workgroup row r traces tile row (r * stride) % rows, the stride coprime
  // to the dispatch's rows (see tile_row_stride); false: image order.
  bool spread_rows = true;
  std::vector<VkDescriptorSet> sets;      // one per frame slot
  std::vector<vk::SpecConstant> spec;     // the scene's sizes and features (the extra-sample stage takes them too)
};

// Whether the frame also traces sample 0's specular chain (shared.h kChain*):
// reprojection through chains is on and some object is a mirror or clear glass.
bool traces_chain(const Scene& scene, const RenderSettings& s);

// The pipeline and the scene's buffers: made before the frame's images, so
// that the driver compiles while memory is still free.
RaytraceStage create_raytrace_stage(const vk::Context& ctx, const Scene& scene, const RenderSettings& s);
// The descriptor sets, once the images exist, sets[slot * 2 + copy]: each
// writes one copy of the outputs that the accumulate stage reads in the next
// frame as the history's (what its pixels showed). raw: the raw colour buffers
// (shared.h kRtBindingColour); target and chain: the chain's images (1x1
// stand-ins when traces_chain is false); guide: the denoise stage's guide
// (kRtBindingGuide, a stand-in without it).
struct RaytraceOutputs {
  std::array<const vk::Buffer*, 2> raw;
  std::array<const vk::Image*, 2> target, chain;
  const vk::Buffer* guide;
};
void write_raytrace_sets(const vk::Context& ctx, RaytraceStage& st, VkDescriptorPool pool,
                         const std::vector<VkBuffer>& frame_uniforms, const RaytraceOutputs& out);
// The raytrace dispatch's grid for a trace fraction of 1 / divisor (shared.h
// kTrace*, as trace_pattern.glsl's trace_grid).
glm::uvec2 trace_grid(uint32_t divisor, uint32_t width, uint32_t height);
// Which pixels of every 2x2 block frame traces (FrameUniforms.trace_pattern's
// phase): over each cycle of `divisor` frames, every one.
uint32_t trace_phase(uint32_t divisor, uint32_t seed, uint32_t frame);
// Records every pass, with the barrier between passes (each blends into the
// raw colour the previous one wrote), over the grid of the traced pixels;
// with divisor > 1 the geometry pass first, over the others.
void record_raytrace(const vk::Context& ctx, VkCommandBuffer cmd, const RaytraceStage& st, uint32_t slot,
                     uint32_t copy, glm::uvec2 grid, uint32_t divisor);
void destroy(const vk::Context& ctx, RaytraceStage& st);

}  // namespace ag
