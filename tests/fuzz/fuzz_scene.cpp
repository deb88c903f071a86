// The scene loader on arbitrary text: parse_scene, its limits (check_scene_counts),
// and what a render does with the scene before the device sees it: the feature
// mask, the choice of layout (uses_bvh, for every --scene-layout), the BVH of a
// large layout and one traversal of it. A scene the loader accepts must hold
// what scene.h promises, since the renderer never validates again.
#include <algorithm>
#include <cstdint>
#include <cmath>
#include <limits>
#include <vector>

#include "../bvh_check.h"
#include "camera/camera.h"
#include "fuzz_common.h"
#include "render/scene_buffers.h"
#include "scene/bvh.h"
#include "scene/features.h"
#include "scene/loader.h"
#include "shared.h"

namespace ag {
namespace {

void check_scene(const Scene& s) {
  AG_FUZZ_CHECK(s.spheres.size() <= kMaxSceneSpheres);
  AG_FUZZ_CHECK(s.planes.size() <= gpu::kMaxPlanes);
  AG_FUZZ_CHECK(s.materials.size() <= kMaxSceneMaterials);
  for (const auto& sp : s.spheres) {
    AG_FUZZ_CHECK(sp.material < s.materials.size());
    AG_FUZZ_CHECK(fuzz::finite(sp.center) && std::isfinite(sp.radius) && sp.radius > 0.0f);
  }
  for (const auto& pl : s.planes) {
    AG_FUZZ_CHECK(pl.material < s.materials.size());
    AG_FUZZ_CHECK(fuzz::finite(pl.normal) && std::isfinite(pl.offset));
    AG_FUZZ_CHECK(std::fabs(glm::length(pl.normal) - 1.0f) < 1e-3f);  // "unit length"
  }
  for (const auto& m : s.materials) {
    if (m.emissive) {
      AG_FUZZ_CHECK(fuzz::finite(m.emission));
      continue;
    }
    const float sum = m.w_diffuse + m.w_metal + m.w_dielectric;
    AG_FUZZ_CHECK(std::isfinite(sum) && std::fabs(sum - 1.0f) < 1e-4f);
    AG_FUZZ_CHECK(m.w_diffuse >= 0 && m.w_metal >= 0 && m.w_dielectric >= 0);
    AG_FUZZ_CHECK(std::isfinite(m.ior) && m.ior > 0.0f && m.fuzz >= 0.0f && m.fuzz <= 1.0f);
    AG_FUZZ_CHECK(std::isfinite(m.checker_size) && m.checker_size > 0.0f);
  }
  AG_FUZZ_CHECK(s.render.width >= 1 && s.render.height >= 1 && s.render.spp >= 1 && s.render.max_depth >= 1);
  // The camera the raytrace stage is given: a finite, orthonormal basis.
  const CameraBasis b = camera_basis(pose_from(s.camera), float(s.render.width) / float(s.render.height));
  fuzz::check_basis(b);
  AG_FUZZ_CHECK(fuzz::finite(b.top_left) && fuzz::finite(b.horizontal) && fuzz::finite(b.vertical));
}

// The hierarchy the shader walks: every sphere in exactly one leaf, every
// node reached once, children inside the node array, never deeper than the
// traversal's stack allows, every compressed box holding what is below it.
void check_bvh(const Bvh& bvh, size_t spheres, const test::PrimitiveBox& prim, uint32_t leaf_size = gpu::kBvhLeafSize) {
  AG_FUZZ_CHECK(!bvh.nodes.empty());
  AG_FUZZ_CHECK(bvh.order.size() == spheres);
  auto empty_slot = [&](const gpu::BvhNode& n, int i) { return n.child[i] == 0; };
  if (spheres == 0) {  // one root with no child: boxes no ray enters
    AG_FUZZ_CHECK(bvh.nodes.size() == 1 && bvh.depth == 1);
    for (int i = 0; i < 4; ++i) AG_FUZZ_CHECK(empty_slot(bvh.nodes[0], i));
    return;
  }
  AG_FUZZ_CHECK(bvh.depth >= 1 && bvh.depth <= gpu::kBvhWideDepth);
  std::vector<uint8_t> seen(spheres, 0);
  for (uint32_t k : bvh.order) {
    AG_FUZZ_CHECK(k < spheres && !seen[k]);
    seen[k] = 1;
  }
  std::vector<uint8_t> reached(bvh.nodes.size(), 0);
  std::vector<std::pair<uint32_t, uint32_t>> stack = {{0, 1}};  // node, depth
  size_t in_leaves = 0;
  while (!stack.empty()) {
    auto [node, depth] = stack.back();
    stack.pop_back();
    AG_FUZZ_CHECK(node < bvh.nodes.size() && !reached[node] && depth <= bvh.depth);
    reached[node] = 1;
    const gpu::BvhNode& n = bvh.nodes[node];
    for (int i = 0; i < 4; ++i) {
      if (empty_slot(n, i)) continue;
      const uint32_t first = n.child[i] >> 4, count = n.child[i] & 15u;
      if (count > 0) {
        AG_FUZZ_CHECK(count <= leaf_size);
        AG_FUZZ_CHECK(uint64_t(first) + count <= spheres);
        in_leaves += count;
      } else {
        AG_FUZZ_CHECK(first > node && first < bvh.nodes.size());  // nodes come after their parent
        stack.push_back({first, depth + 1});
      }
    }
  }
  AG_FUZZ_CHECK(in_leaves == spheres);
  for (uint8_t r : reached) AG_FUZZ_CHECK(r);
  // A tree, then: its boxes walked (recursively) once it is known to be one.
  const test::BoxCheck boxes = test::check_boxes(bvh, prim);
  AG_FUZZ_CHECK(boxes.uncontained.empty() && boxes.primitives == spheres);
  // The root test's box (the primitives' boxes as built: a triangle's padded) holds them all.
  AG_FUZZ_CHECK(glm::all(glm::lessThanEqual(bvh.lo, boxes.lo)) && glm::all(glm::greaterThanEqual(bvh.hi, boxes.hi)));
}

// Mesh objects read no file here (the mesh loaders have a target of their
// own, fuzz_mesh): every one gets a small mesh with vertex normals, a fan and
// a degenerate triangle, so the transforms, normals and lights are fuzzed.
MeshData fixed_mesh(const std::string&, const std::string&, const std::string&) {
  MeshData m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5f, 0.5f, 1}};
  m.normals = {{0, 0, 1}, {0, 0, 1}, {0, 1, 0}, {1, 0, 0}, {0, 0, -1}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {1, 2, 4}};
  m.dropped = 1;
  return m;
}

void check_triangles(const Scene& s) {
  size_t covered = 0;
  for (const auto& m : s.meshes) {
    AG_FUZZ_CHECK(m.first == covered && m.count > 0);
    covered += m.count;
  }
  AG_FUZZ_CHECK(covered == s.triangles.size());
  for (const auto& t : s.triangles) {
    AG_FUZZ_CHECK(t.material < s.materials.size());
    for (int k = 0; k < 3; ++k) {
      AG_FUZZ_CHECK(fuzz::finite(t.p[k]) && fuzz::finite(t.n[k]));
      AG_FUZZ_CHECK(std::fabs(glm::length(t.n[k]) - 1.0f) < 1e-3f);
    }
    AG_FUZZ_CHECK(glm::length(glm::cross(t.p[1] - t.p[0], t.p[2] - t.p[0])) > 0.0f);
  }
  // A triangle's corners (the tree's boxes are these, padded: they hold them).
  auto corners = [&](uint32_t k, glm::vec3& lo, glm::vec3& hi) {
    const Triangle& t = s.triangles[k];
    lo = glm::min(glm::min(t.p[0], t.p[1]), t.p[2]);
    hi = glm::max(glm::max(t.p[0], t.p[1]), t.p[2]);
  };
  if (!s.triangles.empty())
    check_bvh(build_bvh(s.triangles), s.triangles.size(), corners, gpu::kBvhTriangleLeafSize);
}

void run(const std::string& text) {
  Scene s = parse_scene(text, "fuzz.json", fixed_mesh);
  check_scene(s);
  check_triangles(s);
  const uint32_t f = scene_features(s);
  AG_FUZZ_CHECK(!describe_features(f).empty());
  (void)scene_has_specular(s);
  bool built = false;
  for (SceneLayout layout : {SceneLayout::kAuto, SceneLayout::kBlock, SceneLayout::kBvh}) {
    bool large = false;
    fuzz::guarded("uses_bvh", [&] { large = uses_bvh(s, layout); });
    if (!large || built) continue;
    built = true;
    // As create_scene_buffers: the BVH over the scene's spheres, walked by the
    // camera's centre ray the way the shader walks it.
    const Bvh bvh = build_bvh(s.spheres);
    // A sphere's box as build_bvh makes it.
    check_bvh(bvh, s.spheres.size(), [&](uint32_t k, glm::vec3& lo, glm::vec3& hi) {
      lo = s.spheres[k].center - glm::vec3(s.spheres[k].radius);
      hi = s.spheres[k].center + glm::vec3(s.spheres[k].radius);
    });
    const CameraBasis b = camera_basis(pose_from(s.camera), float(s.render.width) / float(s.render.height));
    const glm::vec3 dirs[] = {b.forward, {1, 0, 0}, {0, -1, 0}, {0, 0, 1}, glm::normalize(glm::vec3(-1, 1, -1))};
    // Where single precision has room (no coordinate near its limits, no sphere
    // too small to hit reliably), the tree finds what brute force finds.
    bool moderate = std::fabs(b.origin.x) < 1e4f && std::fabs(b.origin.y) < 1e4f && std::fabs(b.origin.z) < 1e4f;
    for (const auto& sp : s.spheres)
      moderate &= std::fabs(sp.center.x) < 1e4f && std::fabs(sp.center.y) < 1e4f && std::fabs(sp.center.z) < 1e4f &&
                  sp.radius > 1e-2f && sp.radius < 1e4f;
    for (const glm::vec3& d : dirs)
      for (float t_max : {1e30f, std::numeric_limits<float>::infinity()}) {
        const CpuHit hit = closest_sphere_bvh(bvh, s.spheres, b.origin, d, t_max);
        AG_FUZZ_CHECK(hit.sphere < int(s.spheres.size()));
        if (s.spheres.empty()) AG_FUZZ_CHECK(hit.sphere == -1);
        if (moderate) {
          const CpuHit brute = closest_sphere_brute(s.spheres, b.origin, d, t_max);
          // The same sphere, or a tie; or brute force grazes a sphere the tree
          // misses: a ray in the plane of a box face with a zero direction
          // component gets 0 * inf = NaN in the slab test and misses the box
          // (docs/reliability.md: a tangent hit, of measure zero).
          bool grazing = false;
          if (brute.sphere >= 0) {
            const SphereObject& sp = s.spheres[size_t(brute.sphere)];
            const glm::vec3 f = b.origin - sp.center;
            grazing = std::fabs(glm::length(f - glm::dot(f, d) * d) - sp.radius) <= 1e-4f * sp.radius;
          }
          AG_FUZZ_CHECK(hit.sphere == brute.sphere || hit.t == brute.t || grazing);
        }
      }
  }
}

}  // namespace
}  // namespace ag

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ag::fuzz::guarded("parse_scene", [&] { ag::run(text); });
  return 0;
}
