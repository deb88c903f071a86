#include "render/raytrace_stage.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <cstring>

#include "scene/features.h"
#include "shared.h"
#include "vk/barrier.h"
#include "vk/check.h"
#include "vk/context.h"

namespace ag {
namespace {

gpu::Material to_gpu(const Material& m) {
  gpu::Material g{};
  g.diffuse_albedo = glm::vec4(m.diffuse_albedo, m.w_diffuse);
  g.checker_albedo = glm::vec4(m.checker_albedo, m.checker_size);
  g.metal_albedo = glm::vec4(m.metal_albedo, m.w_metal);
  g.absorption = glm::vec4(m.absorption, m.w_dielectric);
  g.emission = glm::vec4(m.emission, 0.0f);
  g.ior = m.ior;
  g.fuzz = m.fuzz;
  g.flags = (m.checker ? gpu::kMatChecker : 0u) | (m.emissive ? gpu::kMatEmissive : 0u);
  return g;
}

}  // namespace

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

RaytraceStage create_raytrace_stage(const vk::Context& ctx, const Scene& scene, const RenderSettings& s,
                                    VkDescriptorPool pool, const std::vector<VkBuffer>& frame_uniforms,
                                    const vk::Buffer& raw, const vk::Image& target,
                                    const vk::Image& chain) {
  RaytraceStage st;
  // The loader caps the counts at the block's sizes.
  st.scene = vk::create_host_buffer(ctx, sizeof(gpu::SceneUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT);
  auto* block = static_cast<gpu::SceneUniforms*>(st.scene.mapped);
  std::memset(block, 0, sizeof(*block));
  for (size_t i = 0; i < scene.spheres.size(); ++i) {
    const auto& sp = scene.spheres[i];
    block->spheres[i] = {glm::vec4(sp.center, sp.radius), sp.material, 0, 0, 0};
  }
  for (size_t i = 0; i < scene.planes.size(); ++i) {
    const auto& pl = scene.planes[i];
    block->planes[i] = {glm::vec4(pl.normal, pl.offset), pl.material, 0, 0, 0};
  }
  for (size_t i = 0; i < scene.materials.size(); ++i) block->materials[i] = to_gpu(scene.materials[i]);
  // Lights for light sampling, chosen with probability proportional to their
  // power (luminance of the radiance times the sphere's area).
  uint32_t lights = 0;
  double total = 0;
  for (const auto& sp : scene.spheres) {
    const Material& m = scene.materials[sp.material];
    if (!m.emissive || lights == gpu::kMaxLights) continue;
    double power = (0.2126 * m.emission.r + 0.7152 * m.emission.g + 0.0722 * m.emission.b) * sp.radius * sp.radius;
    block->lights[lights] = {glm::vec4(sp.center, sp.radius), glm::vec4(m.emission, float(power)), sp.material, 0, 0, 0};
    total += power;
    ++lights;
  }
  for (uint32_t i = 0; i < lights; ++i)
    block->lights[i].radiance_prob.a = total > 0 ? float(block->lights[i].radiance_prob.a / total) : 1.0f / lights;
  st.light_count = lights;

  const std::vector<VkDescriptorType> bindings = {
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kRtBindingFrame
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kRtBindingScene
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kRtBindingColour (the raw colour)
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kRtBindingTarget
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kRtBindingChain
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kRtBindingRayCount
  };
  // Equal passes: the largest divisor of spp within the loop budget.
  const uint32_t max_per_pass =
      s.samples_per_pass ? s.samples_per_pass : std::max(1u, gpu::kLoopBudgetPerPass / (s.max_depth + 1));
  st.samples_per_pass = 1;
  for (uint32_t d = std::min(s.spp, max_per_pass); d >= 1; --d)
    if (s.spp % d == 0) {
      st.samples_per_pass = d;
      break;
    }
  st.passes = s.spp / st.samples_per_pass;
  st.row_stride = s.spread_rows ? tile_row_stride((s.height + gpu::kTileY - 1) / gpu::kTileY) : 1;
  std::vector<vk::SpecConstant>& spec = st.spec;
  spec = {
      {gpu::kSpecSphereCount, uint32_t(scene.spheres.size())},
      {gpu::kSpecPlaneCount, uint32_t(scene.planes.size())},
      {gpu::kSpecMaxDepth, s.max_depth},
      {gpu::kSpecSpp, st.samples_per_pass},
      {gpu::kSpecFeatures, (s.generic ? gpu::kFeatureAll : scene_features(scene)) |
                               (s.inject_nonfinite ? gpu::kFeatureInjectNonFinite : 0u) |
                               (s.light_sampling ? gpu::kFeatureLightSampling : 0u) |
                               (traces_chain(scene, s) ? gpu::kFeatureChain : 0u) |
                               (s.count_rays ? gpu::kFeatureCountRays : 0u)},
      {gpu::kSpecLightCount, st.light_count},
  };
  st.pipeline = vk::create_compute_pipeline(ctx, "raytrace.comp.spv", bindings, spec, VK_NULL_HANDLE,
                                            sizeof(gpu::RaytracePass));

  // Zeroed here, added to by every frame with kFeatureCountRays (host-visible: the host reads it).
  st.ray_count = vk::create_host_buffer(ctx, gpu::kRayCounts * sizeof(uint32_t), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
  std::memset(st.ray_count.mapped, 0, gpu::kRayCounts * sizeof(uint32_t));
  st.sets = vk::allocate_sets(ctx, pool, st.pipeline.set_layout, uint32_t(frame_uniforms.size()));
  for (size_t i = 0; i < st.sets.size(); ++i) {
    vk::write_descriptors(ctx, st.sets[i],
                          {
                              {gpu::kRtBindingFrame, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, frame_uniforms[i]},
                              {gpu::kRtBindingScene, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, st.scene.buffer},
                              {gpu::kRtBindingColour, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, raw.buffer},
                              {gpu::kRtBindingTarget, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_NULL_HANDLE, target.view},
                              {gpu::kRtBindingChain, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_NULL_HANDLE, chain.view},
                              {gpu::kRtBindingRayCount, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, st.ray_count.buffer},
                          });
  }
  return st;
}

void record_raytrace(const vk::Context& ctx, VkCommandBuffer cmd, const RaytraceStage& st, uint32_t slot,
                     uint32_t width, uint32_t height) {
  for (uint32_t p = 0; p < st.passes; ++p) {
    if (p > 0) {
      // This pass reads the mean the previous one wrote to the raw colour
      // buffer, and overwrites it.
      vk::memory_barrier(ctx, cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                         VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                         VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    }
    gpu::RaytracePass pc{p * st.samples_per_pass, p, st.row_stride, 0};
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, st.pipeline.pipeline);
    vkCmdPushConstants(cmd, st.pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(pc), &pc);
    vk::dispatch_2d(cmd, st.pipeline, st.sets[slot], width, height, gpu::kTileX, gpu::kTileY);
  }
}

void destroy(const vk::Context& ctx, RaytraceStage& st) {
  vk::destroy(ctx, st.pipeline);
  vk::destroy(ctx, st.scene);
  vk::destroy(ctx, st.ray_count);
  st.sets.clear();  // freed with their pool
}

}  // namespace ag
