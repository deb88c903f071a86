#include "render/raytrace_stage.h"

#include <algorithm>
#include <cstring>

#include "shared.h"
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

// Storage buffers may not be empty: a scene without planes still gets one
// (unused) element; the loop count comes from the specialisation constant.
template <typename T>
vk::Buffer upload(const vk::Context& ctx, const std::vector<T>& items) {
  vk::Buffer b = vk::create_host_buffer(ctx, std::max<size_t>(1, items.size()) * sizeof(T),
                                        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
  std::memset(b.mapped, 0, b.size);
  if (!items.empty()) std::memcpy(b.mapped, items.data(), items.size() * sizeof(T));
  return b;
}

}  // namespace

RaytraceStage create_raytrace_stage(const vk::Context& ctx, const Scene& scene, const RenderSettings& s,
                                    VkDescriptorPool pool, const std::vector<VkBuffer>& frame_uniforms,
                                    const vk::Image& colour, const vk::Image& distance) {
  RaytraceStage st;
  std::vector<gpu::Sphere> spheres;
  for (const auto& sp : scene.spheres) spheres.push_back({glm::vec4(sp.center, sp.radius), sp.material, 0, 0, 0});
  std::vector<gpu::Plane> planes;
  for (const auto& pl : scene.planes) planes.push_back({glm::vec4(pl.normal, pl.offset), pl.material, 0, 0, 0});
  std::vector<gpu::Material> materials;
  for (const auto& m : scene.materials) materials.push_back(to_gpu(m));
  st.spheres = upload(ctx, spheres);
  st.planes = upload(ctx, planes);
  st.materials = upload(ctx, materials);

  const std::vector<VkDescriptorType> bindings = {
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,  // kRtBindingFrame
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kRtBindingSpheres
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kRtBindingPlanes
      VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,  // kRtBindingMaterials
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kRtBindingColour
      VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,   // kRtBindingDistance
  };
  const std::vector<vk::SpecConstant> spec = {
      {gpu::kSpecSphereCount, uint32_t(scene.spheres.size())},
      {gpu::kSpecPlaneCount, uint32_t(scene.planes.size())},
      {gpu::kSpecMaxDepth, s.max_depth},
      {gpu::kSpecSpp, s.spp},
  };
  st.pipeline = vk::create_compute_pipeline(ctx, "raytrace.comp.spv", bindings, spec);

  st.sets = vk::allocate_sets(ctx, pool, st.pipeline.set_layout, uint32_t(frame_uniforms.size()));
  for (size_t i = 0; i < st.sets.size(); ++i) {
    vk::write_descriptors(ctx, st.sets[i],
                          {
                              {gpu::kRtBindingFrame, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, frame_uniforms[i]},
                              {gpu::kRtBindingSpheres, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, st.spheres.buffer},
                              {gpu::kRtBindingPlanes, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, st.planes.buffer},
                              {gpu::kRtBindingMaterials, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, st.materials.buffer},
                              {gpu::kRtBindingColour, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_NULL_HANDLE, colour.view},
                              {gpu::kRtBindingDistance, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_NULL_HANDLE,
                               distance.view},
                          });
  }
  return st;
}

void record_raytrace(VkCommandBuffer cmd, const RaytraceStage& st, uint32_t slot, uint32_t width,
                     uint32_t height) {
  vk::dispatch_2d(cmd, st.pipeline, st.sets[slot], width, height, gpu::kTileX, gpu::kTileY);
}

void destroy(const vk::Context& ctx, RaytraceStage& st) {
  vk::destroy(ctx, st.pipeline);
  vk::destroy(ctx, st.materials);
  vk::destroy(ctx, st.planes);
  vk::destroy(ctx, st.spheres);
  st.sets.clear();  // freed with their pool
}

}  // namespace ag
