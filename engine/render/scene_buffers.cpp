#include "render/scene_buffers.h"

#include <cstring>
#include <string>

#include "scene/bvh.h"
#include "shared.h"
#include "util/error.h"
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

// Lights for light sampling, chosen with probability proportional to their
// power (luminance of the radiance times the sphere's area).
std::vector<gpu::Light> lights_of(const Scene& scene) {
  std::vector<gpu::Light> lights;
  double total = 0;
  std::vector<double> power;
  for (const auto& sp : scene.spheres) {
    const Material& m = scene.materials[sp.material];
    if (!m.emissive) continue;
    double p = (0.2126 * m.emission.r + 0.7152 * m.emission.g + 0.0722 * m.emission.b) * sp.radius * sp.radius;
    lights.push_back({glm::vec4(sp.center, sp.radius), glm::vec4(m.emission, 0.0f), sp.material, 0, 0, 0});
    power.push_back(p);
    total += p;
  }
  for (size_t i = 0; i < lights.size(); ++i)
    lights[i].radiance_prob.a = total > 0 ? float(power[i] / total) : 1.0f / float(lights.size());
  return lights;
}

// A large scene's array, which the shaders read through its device address.
template <typename T>
vk::Buffer upload(const vk::Context& ctx, const std::vector<T>& data, uint64_t& bytes, const char* what) {
  // At least one element: a scene without lights still has an address to give.
  // Storage-buffer usage too, though no descriptor names it: the memory is then
  // aligned to minStorageBufferOffsetAlignment, as buffer_reference_align = 16
  // (scene_access.glsl) assumes.
  const VkDeviceSize size = std::max<VkDeviceSize>(sizeof(T), data.size() * sizeof(T));
  vk::Buffer b = vk::create_host_buffer(
      ctx, size, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT, what);
  std::memset(b.mapped, 0, size);
  if (!data.empty()) std::memcpy(b.mapped, data.data(), data.size() * sizeof(T));
  bytes += size;
  return b;
}

bool fits_block(const Scene& scene, size_t lights) {
  return scene.spheres.size() <= gpu::kMaxSpheres && scene.materials.size() <= gpu::kMaxMaterials &&
         lights <= gpu::kMaxLights;
}

size_t light_count(const Scene& scene) {
  size_t n = 0;
  for (const auto& sp : scene.spheres) n += scene.materials[sp.material].emissive;
  return n;
}

}  // namespace

bool uses_bvh(const Scene& scene, SceneLayout layout) {
  const size_t lights = light_count(scene);
  const bool fits = fits_block(scene, lights);
  if (layout == SceneLayout::kBlock && !fits)
    throw InputError(scene.path + ": --scene-layout block: the uniform block holds at most " +
                     std::to_string(gpu::kMaxSpheres) + " spheres, " + std::to_string(gpu::kMaxMaterials) +
                     " materials and " + std::to_string(gpu::kMaxLights) + " lights; the scene has " +
                     std::to_string(scene.spheres.size()) + ", " + std::to_string(scene.materials.size()) + " and " +
                     std::to_string(lights));
  if (layout == SceneLayout::kBlock) return false;
  if (layout == SceneLayout::kBvh || !fits) return true;
  return scene.spheres.size() >= kBvhSwitchSpheres;
}

namespace {

void fill_scene_buffers(const vk::Context& ctx, const Scene& scene, SceneLayout layout, SceneBuffers& b) {
  b.large = uses_bvh(scene, layout);
  const std::vector<gpu::Light> lights = lights_of(scene);
  b.light_count = uint32_t(lights.size());

  b.block = vk::create_host_buffer(ctx, sizeof(gpu::SceneUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                                   "the scene block");
  b.bytes += sizeof(gpu::SceneUniforms);
  auto* block = static_cast<gpu::SceneUniforms*>(b.block.mapped);
  std::memset(block, 0, sizeof(*block));
  for (size_t i = 0; i < scene.planes.size(); ++i) {
    const auto& pl = scene.planes[i];
    block->planes[i] = {glm::vec4(pl.normal, pl.offset), pl.material, 0, 0, 0};
  }
  if (!b.large) {
    for (size_t i = 0; i < scene.spheres.size(); ++i) {
      const auto& sp = scene.spheres[i];
      block->spheres[i] = {glm::vec4(sp.center, sp.radius), sp.material, 0, 0, 0};
    }
    for (size_t i = 0; i < scene.materials.size(); ++i) block->materials[i] = to_gpu(scene.materials[i]);
    for (size_t i = 0; i < lights.size(); ++i) block->lights[i] = lights[i];
    return;
  }
  // The spheres in the BVH's leaf order: a chain vertex names sphere k + 1 of
  // this order, which only the shaders see.
  Bvh bvh = build_bvh(scene.spheres);
  std::vector<gpu::Sphere> spheres(scene.spheres.size());
  for (size_t k = 0; k < bvh.order.size(); ++k) {
    const auto& sp = scene.spheres[bvh.order[k]];
    spheres[k] = {glm::vec4(sp.center, sp.radius), sp.material, 0, 0, 0};
  }
  std::vector<gpu::Material> materials;
  for (const auto& m : scene.materials) materials.push_back(to_gpu(m));
  b.spheres = upload(ctx, spheres, b.bytes, "the scene's spheres");
  b.materials = upload(ctx, materials, b.bytes, "the scene's materials");
  b.lights = upload(ctx, lights, b.bytes, "the scene's lights");
  b.bvh = upload(ctx, bvh.nodes, b.bytes, "the BVH");
  auto split = [](VkDeviceAddress a) { return glm::uvec2(uint32_t(a), uint32_t(a >> 32)); };
  block->addresses.spheres_materials = glm::uvec4(split(b.spheres.address), split(b.materials.address));
  block->addresses.lights_bvh = glm::uvec4(split(b.lights.address), split(b.bvh.address));
  b.bvh_nodes = uint32_t(bvh.nodes.size());
  b.bvh_depth = bvh.depth;
  b.bvh_build_ms = bvh.build_ms;
}

}  // namespace

SceneBuffers create_scene_buffers(const vk::Context& ctx, const Scene& scene, SceneLayout layout) {
  SceneBuffers b;
  try {
    fill_scene_buffers(ctx, scene, layout, b);
  } catch (...) {
    destroy(ctx, b);  // out of memory half-way: nothing is left behind
    throw;
  }
  return b;
}

void destroy(const vk::Context& ctx, SceneBuffers& b) {
  for (vk::Buffer* x : {&b.block, &b.spheres, &b.materials, &b.lights, &b.bvh}) vk::destroy(ctx, *x);
}

}  // namespace ag
