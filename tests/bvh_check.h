// bvh_check.h: the walk of a built BVH that the BVH tests and the scene fuzzer
// share: every child slot's compressed box (shared.h BvhNode), decoded by
// child_box as the shader decodes it, must hold the boxes of the primitives
// below it.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "scene/bvh.h"

namespace ag::test {

// A primitive's box by its index in the scene (a sphere's, or a triangle's corners).
using PrimitiveBox = std::function<void(uint32_t, glm::vec3&, glm::vec3&)>;

// What the walk found: the union of the primitives' boxes, how many primitives
// the leaves hold, and the slots (node, slot) whose box does not hold its subtree.
struct BoxCheck {
  glm::vec3 lo{std::numeric_limits<float>::infinity()}, hi{-std::numeric_limits<float>::infinity()};
  size_t primitives = 0;
  std::vector<std::pair<uint32_t, int>> uncontained;
};

// The union of the boxes below ref (a slot's child, first << 4 | count), into lo, hi.
inline void subtree_box(const Bvh& bvh, uint32_t ref, const PrimitiveBox& prim, BoxCheck& check, glm::vec3& lo,
                        glm::vec3& hi) {
  lo = glm::vec3(std::numeric_limits<float>::infinity());
  hi = -lo;
  const uint32_t first = ref >> 4, count = ref & 15u;
  if (count > 0) {
    for (uint32_t k = first; k < first + count; ++k) {
      glm::vec3 a, b;
      prim(bvh.order[k], a, b);
      lo = glm::min(lo, a);
      hi = glm::max(hi, b);
    }
    check.primitives += count;
    return;
  }
  const gpu::BvhNode& n = bvh.nodes[first];
  for (int i = 0; i < 4; ++i) {
    if (n.child[i] == 0) continue;  // an empty slot
    glm::vec3 a, b, box_lo, box_hi;
    subtree_box(bvh, n.child[i], prim, check, a, b);
    child_box(n, i, box_lo, box_hi);
    if (!glm::all(glm::lessThanEqual(box_lo, a)) || !glm::all(glm::greaterThanEqual(box_hi, b)))
      check.uncontained.push_back({first, i});
    lo = glm::min(lo, a);
    hi = glm::max(hi, b);
  }
}

// The whole tree from its root (node 0, reached as ref 0). It recurses: walk a
// tree only once its structure is known to be one (every node reached once).
inline BoxCheck check_boxes(const Bvh& bvh, const PrimitiveBox& prim) {
  BoxCheck check;
  subtree_box(bvh, 0, prim, check, check.lo, check.hi);
  return check;
}

}  // namespace ag::test
