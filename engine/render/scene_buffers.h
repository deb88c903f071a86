// scene_buffers.h: the scene as the shaders read it. A small scene is one
// uniform block (shared.h SceneUniforms): llvmpipe reads a uniform at a
// uniform offset once for all lanes, and the raytrace loops unroll over its
// counts. A large one (shared.h kFeatureBvh) keeps its spheres, materials and
// lights in buffers and its spheres in a BVH (scene/bvh.h), which the shaders
// read through the buffers' device addresses, given in the block
// (SceneAddresses); its planes, few and unbounded, stay in the block and are
// tested apart. A scene's triangles, in either layout, live in buffers with a
// BVH of their own, read through addresses in the block: a mesh beside a few
// spheres keeps the spheres' unrolled loop (twice as fast as their BVH on the
// bunny scene).
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <vector>

#include "render/settings.h"
#include "scene/scene.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

namespace ag {

struct SceneBuffers {
  vk::Buffer block;                            // SceneUniforms
  vk::Buffer spheres, materials, lights, bvh;  // a large scene's; none for a small one
  vk::Buffer emitters, triangles, shading, triangle_bvh;  // a large scene's mesh lights and triangles
  bool large = false;
  uint32_t light_count = 0;
  uint32_t bvh_nodes = 0, bvh_depth = 0;  // the spheres' BVH
  double bvh_build_ms = 0;
  uint32_t triangle_count = 0, triangle_nodes = 0, triangle_depth = 0;  // the triangles' BVH
  bool block_triangles = false;  // at most kMaxBlockTriangles: in the block, no tree
  double triangle_build_ms = 0;
  uint64_t bytes = 0;  // the scene's buffers, in all
};

// Spheres from which auto takes the BVH (docs/performance.md, "Scenes of any size"): the
// block's unrolled loop is faster below, even with 63 spheres, and the two tie at 64.
inline constexpr uint32_t kBvhSwitchSpheres = 64;

// Whether the scene takes the large layout: it does not fit the block, or
// layout says so, or (auto) it has at least kBvhSwitchSpheres spheres.
// Throws InputError when layout is kBlock and the scene does not fit.
bool uses_bvh(const Scene& scene, SceneLayout layout);

SceneBuffers create_scene_buffers(const vk::Context& ctx, const Scene& scene, SceneLayout layout);
void destroy(const vk::Context& ctx, SceneBuffers& b);

}  // namespace ag
