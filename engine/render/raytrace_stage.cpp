#include "render/raytrace_stage.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <cstring>

#include "scene/features.h"
#include "shared.h"
#include "util/hash.h"
#include "vk/barrier.h"
#include "vk/check.h"
#include "vk/context.h"

namespace ag {

// llvmpipe hands each of its threads one contiguous block of a dispatch's
// workgroups, in row-major order: with the tiles in image order one thread gets
// the sky (cheap) and the other the ground (expensive), and the first waits for
// the second at the end of the dispatch. Visiting the tile rows with a stride
// near rows/phi, coprime to the row count (so it is a permutation), gives every
// contiguous block rows from all over the image. Same pixels, same samples,
// same bytes; only the order of the workgroups changes.
static uint32_t tile_row_stride(uint32_t rows) {
  if (rows < 3) return 1;
  uint32_t s = std::max(2u, uint32_t(std::lround(rows * 0.6180339887)));
  while (std::gcd(s, rows) != 1) ++s;
  return s % rows;
}

bool traces_chain(const Scene& scene, const RenderSettings& s) {
  return s.accumulate == gpu::kAccumReproject && (s.reproject_flags & gpu::kReprojChain) != 0 &&
         scene_has_specular(scene);
}

RaytraceStage create_raytrace_stage(const vk::Context& ctx, const Scene& scene, const RenderSettings& s) {
  RaytraceStage st;
  // Out of memory half-way (a throw below): what was made goes too.
  struct Guard {
    const vk::Context& ctx;
    RaytraceStage& st;
    bool armed = true;
    ~Guard() {
      if (armed) destroy(ctx, st);
    }
  } guard{ctx, st};
  st.scene = create_scene_buffers(ctx, scene, s.scene_layout);

  std::vector<VkDescriptorType> bindings = {
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kRtBindingFrame
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kRtBindingScene
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kRtBindingColour (the raw colour)
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kRtBindingTarget
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kRtBindingChain
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kRtBindingRayCount
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kRtBindingGuide
  };
  // Equal passes: the largest divisor of spp within the loop budget. A ray
  // through the BVH loops over the nodes it visits (at most about eight a
  // level of the 4-wide tree, the pops included) and a leaf's spheres, for
  // the path segment and its shadow ray.
  // With meshes, the triangles' tree too, and a mesh light's binary search.
  const bool trees = st.scene.large || st.scene.triangle_count > 0;
  const uint32_t per_segment =
      trees ? 2 * (8 * (st.scene.bvh_depth + st.scene.triangle_depth) + gpu::kBvhLeafSize + gpu::kBvhTriangleLeafSize) + 32 : 1;
  const uint32_t max_per_pass = s.samples_per_pass
                                    ? s.samples_per_pass
                                    : std::max(1u, gpu::kLoopBudgetPerPass / ((s.max_depth + 1) * per_segment));
  st.samples_per_pass = 1;
  for (uint32_t d = std::min(s.spp, max_per_pass); d >= 1; --d)
    if (s.spp % d == 0) {
      st.samples_per_pass = d;
      break;
    }
  st.passes = s.spp / st.samples_per_pass;
  st.spread_rows = s.spread_rows;
  std::vector<vk::SpecConstant>& spec = st.spec;
  spec = {
      {gpu::kSpecSphereCount, uint32_t(scene.spheres.size())},
      {gpu::kSpecPlaneCount, uint32_t(scene.planes.size())},
      {gpu::kSpecMaxDepth, s.max_depth},
      {gpu::kSpecSpp, st.samples_per_pass},
      {gpu::kSpecFeatures, (s.generic ? gpu::kFeatureAll : scene_features(scene)) | (scene_features(scene) & gpu::kFeatureMesh) |
                               (s.inject_nonfinite ? gpu::kFeatureInjectNonFinite : 0u) |
                               (s.light_sampling ? gpu::kFeatureLightSampling : 0u) |
                               (traces_chain(scene, s) ? gpu::kFeatureChain : 0u) |
                               (s.count_rays ? gpu::kFeatureCountRays : 0u) |
                               (s.denoise != gpu::kDenoiseOff && s.accumulate != 0 ? gpu::kFeatureGuide : 0u) |
                               (st.scene.large ? gpu::kFeatureBvh : 0u)},
      {gpu::kSpecLightCount, st.scene.light_count},
      {gpu::kSpecBlockTriangles, st.scene.block_triangles ? st.scene.triangle_count : 0u},
  };
  st.pipeline = vk::create_compute_pipeline(ctx, "raytrace.comp.spv", bindings, spec, VK_NULL_HANDLE,
                                            sizeof(gpu::RaytracePass));
  if (s.trace_divisor != gpu::kTraceAll && s.accumulate != gpu::kAccumNone) {
    std::vector<vk::SpecConstant> geometry_spec = spec;
    geometry_spec.push_back({gpu::kSpecGeometryOnly, 1u});
    st.geometry = vk::create_compute_pipeline(ctx, "raytrace.comp.spv", bindings, geometry_spec, VK_NULL_HANDLE,
                                              sizeof(gpu::RaytracePass));
  }

  // Zeroed here, added to by every frame with kFeatureCountRays (host-visible: the host reads it).
  st.ray_count = vk::create_host_buffer(ctx, gpu::kRayCounts * sizeof(uint32_t), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                        "the ray counter");
  std::memset(st.ray_count.mapped, 0, gpu::kRayCounts * sizeof(uint32_t));
  guard.armed = false;
  return st;
}

void write_raytrace_sets(const vk::Context& ctx, RaytraceStage& st, VkDescriptorPool pool,
                         const std::vector<VkBuffer>& frame_uniforms, const RaytraceOutputs& out) {
  st.sets = vk::allocate_sets(ctx, pool, st.pipeline.set_layout, uint32_t(2 * frame_uniforms.size()));
  for (size_t i = 0; i < st.sets.size(); ++i) {
    const size_t copy = i % 2;
    std::vector<vk::DescriptorWrite> writes = {
        {gpu::kRtBindingFrame, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, frame_uniforms[i / 2]},
        {gpu::kRtBindingScene, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, st.scene.block.buffer},
        {gpu::kRtBindingColour, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, out.raw[copy]->buffer},
        {gpu::kRtBindingTarget, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_NULL_HANDLE, out.target[copy]->view},
        {gpu::kRtBindingChain, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_NULL_HANDLE, out.chain[copy]->view},
        {gpu::kRtBindingRayCount, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, st.ray_count.buffer},
        {gpu::kRtBindingGuide, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, out.guide->buffer},
    };
    vk::write_descriptors(ctx, st.sets[i], writes);
  }
}

glm::uvec2 trace_grid(uint32_t divisor, uint32_t width, uint32_t height) {
  if (divisor == gpu::kTraceHalf) return {(width + 1) / 2, height};
  if (divisor == gpu::kTraceQuarter) return {(width + 1) / 2, (height + 1) / 2};
  return {width, height};
}

uint32_t trace_phase(uint32_t divisor, uint32_t seed, uint32_t frame) {
  if (divisor == gpu::kTraceAll) return 0;
  // A hash of the seed and the frame's cycle (of `divisor` frames) picks the
  // order in which the cycle visits the pixels of a 2x2 block, so that the
  // order does not repeat in a pattern the eye picks up.
  const uint32_t cycle = frame / divisor, step = frame % divisor;
  const uint32_t h = pcg_hash((seed ^ 0x85ebca6bu) + cycle * 2891336453u);
  if (divisor == gpu::kTraceHalf) return (step + h) & 1u;
  static constexpr uint8_t kOrders[24][4] = {
      {0, 1, 2, 3}, {0, 1, 3, 2}, {0, 2, 1, 3}, {0, 2, 3, 1}, {0, 3, 1, 2}, {0, 3, 2, 1},
      {1, 0, 2, 3}, {1, 0, 3, 2}, {1, 2, 0, 3}, {1, 2, 3, 0}, {1, 3, 0, 2}, {1, 3, 2, 0},
      {2, 0, 1, 3}, {2, 0, 3, 1}, {2, 1, 0, 3}, {2, 1, 3, 0}, {2, 3, 0, 1}, {2, 3, 1, 0},
      {3, 0, 1, 2}, {3, 0, 2, 1}, {3, 1, 0, 2}, {3, 1, 2, 0}, {3, 2, 0, 1}, {3, 2, 1, 0}};
  return kOrders[h % 24][step];
}

void record_raytrace(const vk::Context& ctx, VkCommandBuffer cmd, const RaytraceStage& st, uint32_t slot,
                     uint32_t copy, glm::uvec2 grid, uint32_t divisor) {
  const VkDescriptorSet set = st.sets[slot * 2 + copy];
  if (divisor != gpu::kTraceAll && st.geometry.pipeline) {
    // The pixels not traced: their first hit, chain and guide (cheap: one ray
    // and the chain's, coherent), an invocation for the pattern's other pixels
    // of each cell of the trace grid. Then a barrier: both passes write the
    // raw colour buffer and the chain's images, at other pixels.
    gpu::RaytracePass pc{0, 0, 1, 0};
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, st.geometry.pipeline);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, st.geometry.layout, 0, 1, &set, 0, nullptr);
    vkCmdPushConstants(cmd, st.geometry.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(pc), &pc);
    vkCmdDispatch(cmd, (grid.x + gpu::kTileX - 1) / gpu::kTileX, (grid.y + gpu::kTileY - 1) / gpu::kTileY, 1);
    vk::memory_barrier(ctx, cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
  }
  const uint32_t row_stride = st.spread_rows ? tile_row_stride((grid.y + gpu::kTileY - 1) / gpu::kTileY) : 1;
  for (uint32_t p = 0; p < st.passes; ++p) {
    if (p > 0) {
      // This pass reads the mean the previous one wrote to the raw colour
      // buffer, and overwrites it.
      vk::memory_barrier(ctx, cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                         VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                         VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    }
    gpu::RaytracePass pc{p * st.samples_per_pass, p, row_stride, 0};
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, st.pipeline.pipeline);
    vkCmdPushConstants(cmd, st.pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(pc), &pc);
    vk::dispatch_2d(cmd, st.pipeline, set, grid.x, grid.y, gpu::kTileX, gpu::kTileY);
  }
}

void destroy(const vk::Context& ctx, RaytraceStage& st) {
  vk::destroy(ctx, st.pipeline);
  vk::destroy(ctx, st.geometry);
  destroy(ctx, st.scene);
  vk::destroy(ctx, st.ray_count);
  st.sets.clear();  // freed with their pool
}

}  // namespace ag
