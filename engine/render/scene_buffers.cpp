#include "render/scene_buffers.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "scene/bvh.h"
#include "scene/features.h"
#include "shared.h"
#include "util/error.h"
#include "vk/context.h"

namespace ag {
namespace {

// light: the light an emitter is (Lights::material_light), else anything.
gpu::Material to_gpu(const Material& m, uint32_t light) {
  gpu::Material g{};
  g.diffuse_albedo = glm::vec4(m.diffuse_albedo, m.w_diffuse);
  g.checker_albedo = glm::vec4(m.checker_albedo, m.checker_size);
  g.metal_albedo = glm::vec4(m.metal_albedo, m.w_metal);
  g.absorption = glm::vec4(m.absorption, m.w_dielectric);
  g.emission = glm::vec4(m.emission, 0.0f);
  g.ior = m.ior;
  g.fuzz = m.fuzz;
  g.flags = (m.checker ? gpu::kMatChecker : 0u) | (m.emissive ? gpu::kMatEmissive : 0u);
  g.light = light;
  return g;
}

float luminance(glm::vec3 c) { return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b; }

// Lights for light sampling, chosen with probability proportional to their
// power: the luminance of the radiance times the emitting area (a sphere's
// whole surface, a mesh's triangles' front faces; the factor pi of both
// cancels). Every emissive sphere and mesh object has a material of its own
// (the loader makes the copies), so a material names one light.
struct Lights {
  std::vector<gpu::Light> lights;
  std::vector<gpu::Emitter> emitters;       // the mesh lights' triangles, light by light
  std::vector<uint32_t> material_light;     // by material: the light whose material it is, else 0
};

Lights lights_of(const Scene& scene) {
  Lights out;
  std::vector<double> power;
  for (const auto& sp : scene.spheres) {
    const Material& m = scene.materials[sp.material];
    if (!m.emissive) continue;
    out.lights.push_back({glm::vec4(sp.center, sp.radius), glm::vec4(m.emission, 0.0f), sp.material,
                          gpu::kLightSphere, 0, 0, 0.0f, 0, 0, 0});
    power.push_back(double(luminance(m.emission)) * 4.0 * M_PI * double(sp.radius) * double(sp.radius));
  }
  // Mesh lights: the emissive triangles grouped by material, in scene order.
  std::vector<std::vector<uint32_t>> by_material(scene.materials.size());
  for (uint32_t i = 0; i < scene.triangles.size(); ++i)
    if (scene.materials[scene.triangles[i].material].emissive) by_material[scene.triangles[i].material].push_back(i);
  for (uint32_t mat = 0; mat < by_material.size(); ++mat) {
    if (by_material[mat].empty()) continue;
    const Material& m = scene.materials[mat];
    const uint32_t first = uint32_t(out.emitters.size());
    double area = 0;
    for (uint32_t i : by_material[mat]) {
      const Triangle& t = scene.triangles[i];
      const glm::vec3 e1 = t.p[1] - t.p[0], e2 = t.p[2] - t.p[0];
      area += 0.5 * double(glm::length(glm::cross(e1, e2)));
      out.emitters.push_back({glm::vec4(t.p[0], float(area)), glm::vec4(e1, 0.0f), glm::vec4(e2, 0.0f)});
    }
    for (uint32_t k = first; k < out.emitters.size(); ++k)
      out.emitters[k].p0_cdf.w = k + 1 == out.emitters.size() ? 1.0f : float(out.emitters[k].p0_cdf.w / area);
    out.lights.push_back({glm::vec4(0.0f, 0.0f, 0.0f, float(area)), glm::vec4(m.emission, 0.0f), mat,
                          gpu::kLightMesh, first, uint32_t(out.emitters.size()) - first, 0.0f, 0, 0, 0});
    power.push_back(double(luminance(m.emission)) * area);
  }
  double total = 0;
  for (double p : power) total += p;
  // The CDF the shader searches (sample_light): float sums in light order, as
  // a running sum over the lights in the shader would make them.
  float cdf = 0.0f;
  out.material_light.assign(scene.materials.size(), 0u);
  for (size_t i = 0; i < out.lights.size(); ++i) {
    out.lights[i].radiance_prob.a = total > 0 ? float(power[i] / total) : 1.0f / float(out.lights.size());
    cdf += out.lights[i].radiance_prob.a;
    out.lights[i].cdf = cdf;
    out.material_light[out.lights[i].material] = uint32_t(i);
  }
  return out;
}

// Octahedral encoding of a unit vector in two snorm16 (guide.glsl decodes the same way).
uint32_t pack_octahedral(glm::vec3 n) {
  n /= std::fabs(n.x) + std::fabs(n.y) + std::fabs(n.z);
  glm::vec2 e(n.x, n.y);
  if (n.z < 0.0f) e = (1.0f - glm::abs(glm::vec2(e.y, e.x))) * glm::vec2(e.x >= 0 ? 1.0f : -1.0f, e.y >= 0 ? 1.0f : -1.0f);
  auto q = [](float v) { return uint32_t(uint16_t(int16_t(std::lround(std::clamp(v, -1.0f, 1.0f) * 32767.0f)))); };
  return q(e.x) | (q(e.y) << 16);
}

// Two buffers' device addresses as the block gives them (shared.h
// SceneAddresses): low and high 32 bits of each.
glm::uvec4 address_pair(const vk::Buffer& x, const vk::Buffer& y) {
  return glm::uvec4(uint32_t(x.address), uint32_t(x.address >> 32), uint32_t(y.address), uint32_t(y.address >> 32));
}

// The box around a BVH's root: the union of its primitives' boxes, exact (the
// nodes' compressed boxes only contain theirs); lo = +inf, hi = -inf without any.
void tree_bounds(const Bvh& bvh, glm::vec4& lo, glm::vec4& hi) {
  const float inf = std::numeric_limits<float>::infinity();
  lo = bvh.order.empty() ? glm::vec4(inf) : glm::vec4(bvh.lo, 0.0f);
  hi = bvh.order.empty() ? glm::vec4(-inf) : glm::vec4(bvh.hi, 0.0f);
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


}  // namespace

bool uses_bvh(const Scene& scene, SceneLayout layout) {
  const size_t lights = scene_light_count(scene);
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

// A scene's triangles, in either layout: in buffers, in the leaf order of
// their BVH (a chain names triangle k of it), with their normals, the BVH and
// the mesh lights' triangles, all read through the addresses in the block.
void upload_triangles(const vk::Context& ctx, const Scene& scene, const Lights& lit, SceneBuffers& b,
                      gpu::SceneUniforms* block) {
  b.emitters = upload(ctx, lit.emitters, b.bytes, "the mesh lights' triangles");
  // Few triangles: in the block too, in scene order (the buffers' order then), and no tree.
  b.block_triangles = scene.triangles.size() <= gpu::kMaxBlockTriangles;
  const Bvh tri_bvh = build_bvh(b.block_triangles ? std::vector<Triangle>{} : scene.triangles);
  b.triangle_build_ms = tri_bvh.build_ms;
  {
    std::vector<gpu::Triangle> tris(scene.triangles.size());
    std::vector<gpu::TriangleShading> shading(scene.triangles.size());
    for (size_t k = 0; k < tris.size(); ++k) {
      const Triangle& t = scene.triangles[b.block_triangles ? k : tri_bvh.order[k]];
      const bool smooth = t.n[0] != t.n[1] || t.n[0] != t.n[2];
      uint32_t material = t.material, flags = smooth ? gpu::kTriSmooth : 0u;
      float mat_bits, flag_bits;
      std::memcpy(&mat_bits, &material, 4);
      std::memcpy(&flag_bits, &flags, 4);
      tris[k] = {glm::vec4(t.p[0], mat_bits), glm::vec4(t.p[1], flag_bits), glm::vec4(t.p[2], 0.0f)};
      shading[k].normals = glm::uvec4(pack_octahedral(t.n[0]), pack_octahedral(t.n[1]), pack_octahedral(t.n[2]), 0u);
    }
    if (b.block_triangles) std::copy(tris.begin(), tris.end(), block->triangles);
    b.triangles = upload(ctx, tris, b.bytes, "the scene's triangles");
    b.shading = upload(ctx, shading, b.bytes, "the triangles' normals");
  }
  b.triangle_bvh = upload(ctx, tri_bvh.nodes, b.bytes, "the triangles' BVH");
  tree_bounds(tri_bvh, block->tree_bounds[2], block->tree_bounds[3]);
  block->addresses.triangles_shading = address_pair(b.triangles, b.shading);
  block->addresses.triangle_bvh_emitters = address_pair(b.triangle_bvh, b.emitters);
  b.triangle_count = uint32_t(scene.triangles.size());
  b.triangle_nodes = uint32_t(tri_bvh.nodes.size());
  b.triangle_depth = tri_bvh.depth;
}

void fill_scene_buffers(const vk::Context& ctx, const Scene& scene, SceneLayout layout, SceneBuffers& b) {
  b.large = uses_bvh(scene, layout);
  const Lights lit = lights_of(scene);
  const std::vector<gpu::Light>& lights = lit.lights;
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
  if (!scene.triangles.empty()) upload_triangles(ctx, scene, lit, b, block);
  if (!b.large) {
    for (size_t i = 0; i < scene.spheres.size(); ++i) {
      const auto& sp = scene.spheres[i];
      block->spheres[i] = {glm::vec4(sp.center, sp.radius), sp.material, 0, 0, 0};
    }
    for (size_t i = 0; i < scene.materials.size(); ++i)
      block->materials[i] = to_gpu(scene.materials[i], lit.material_light[i]);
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
  for (size_t i = 0; i < scene.materials.size(); ++i) materials.push_back(to_gpu(scene.materials[i], lit.material_light[i]));
  b.spheres = upload(ctx, spheres, b.bytes, "the scene's spheres");
  b.materials = upload(ctx, materials, b.bytes, "the scene's materials");
  b.lights = upload(ctx, lights, b.bytes, "the scene's lights");
  b.bvh = upload(ctx, bvh.nodes, b.bytes, "the BVH");
  tree_bounds(bvh, block->tree_bounds[0], block->tree_bounds[1]);
  block->addresses.spheres_materials = address_pair(b.spheres, b.materials);
  block->addresses.lights_bvh = address_pair(b.lights, b.bvh);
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
  for (vk::Buffer* x : {&b.block, &b.spheres, &b.materials, &b.lights, &b.bvh, &b.emitters, &b.triangles, &b.shading,
                        &b.triangle_bvh})
    vk::destroy(ctx, *x);
}

}  // namespace ag
