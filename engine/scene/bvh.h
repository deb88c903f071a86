// bvh.h: bounding volume hierarchies over a scene's spheres and over its
// triangles (one tree for each kind: a leaf of one kind is one unrolled loop in
// the shader, where a mixed leaf would run both tests in every lane on
// llvmpipe), built on the CPU at load time.
//
// Binned SAH builds a binary tree, which is collapsed into a 4-wide one, the
// layout the shader's traversal reads (shared.h BvhNode: a node holds its
// four children's boxes, compressed to a byte a coordinate). The spheres are
// reordered so that every leaf's spheres are contiguous.
#pragma once

#include <cstdint>
#include <vector>

#include "scene/scene.h"
#include "shared.h"

namespace ag {

struct Bvh {
  std::vector<gpu::BvhNode> nodes;  // nodes[0] is the root
  std::vector<uint32_t> order;      // the primitive at leaf slot k is spheres[order[k]] (triangles[order[k]])
  glm::vec3 lo{0.0f}, hi{0.0f};     // the root's box: the union of the primitives' boxes (0 without any)
  uint32_t depth = 0;               // the longest root-to-leaf path, in wide nodes
  uint32_t binary_depth = 0;        // of the binary tree it was collapsed from, in its nodes
  double build_ms = 0;
};

// Builds the hierarchy over spheres. The binary tree is never deeper than
// gpu::kBvhMaxDepth, so the wide one never deeper than gpu::kBvhWideDepth (the
// shader's stack): where the SAH would go deeper, the split is at the median.
Bvh build_bvh(const std::vector<SphereObject>& spheres);
// The same over triangles, by their boxes (centroid: the box's centre).
Bvh build_bvh(const std::vector<Triangle>& triangles);

// Child slot i's box of a node as the shader decodes it (trace.glsl
// intersect_boxes); it contains the child's own box. Meaningless for an empty
// slot (child 0).
void child_box(const gpu::BvhNode& n, int i, glm::vec3& lo, glm::vec3& hi);

// Brute force and BVH closest hits on the CPU, for the tests (and nothing
// else): the index into spheres of the nearest hit along the ray in (t_min,
// t_max), or -1.
struct CpuHit {
  int sphere = -1;  // the sphere's (triangle's) index
  float t = 0;
};
CpuHit closest_sphere_brute(const std::vector<SphereObject>& spheres, glm::vec3 o, glm::vec3 d, float t_max);
CpuHit closest_sphere_bvh(const Bvh& bvh, const std::vector<SphereObject>& spheres, glm::vec3 o, glm::vec3 d,
                          float t_max);
// Whether any sphere lies along the ray in (0, t_max): the shadow rays'
// traversal (trace.glsl sphere_blocks_bvh), step for step.
bool any_sphere_bvh(const Bvh& bvh, const std::vector<SphereObject>& spheres, glm::vec3 o, glm::vec3 d, float t_max);
// The same over triangles, with the shader's watertight test (trace.glsl intersect_triangle).
CpuHit closest_triangle_brute(const std::vector<Triangle>& triangles, glm::vec3 o, glm::vec3 d, float t_max);
CpuHit closest_triangle_bvh(const Bvh& bvh, const std::vector<Triangle>& triangles, glm::vec3 o, glm::vec3 d,
                            float t_max);
bool any_triangle_bvh(const Bvh& bvh, const std::vector<Triangle>& triangles, glm::vec3 o, glm::vec3 d, float t_max);

}  // namespace ag
