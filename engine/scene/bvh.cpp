#include "scene/bvh.h"

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ag {
namespace {

struct Box {
  glm::vec3 lo{std::numeric_limits<float>::infinity()};
  glm::vec3 hi{-std::numeric_limits<float>::infinity()};
  void grow(const Box& b) {
    lo = glm::min(lo, b.lo);
    hi = glm::max(hi, b.hi);
  }
  void grow(glm::vec3 p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  float area() const {
    glm::vec3 e = glm::max(hi - lo, glm::vec3(0.0f));
    return 2.0f * (e.x * e.y + e.y * e.z + e.z * e.x);
  }
};

constexpr int kBins = 16;
// A traversal step (a node's 28 gathers on llvmpipe) against a triangle test
// (9): with leaves of up to 8, about 1.2x faster on the bunny scene than the
// spheres' 1 and 4 (docs/performance.md, "Meshes").
constexpr float kTriangleTraversalCost = 2.0f;

// A node of the binary tree the wide one is collapsed from: its two children
// side by side from first (count 0), or a leaf of count spheres from first.
struct BinNode {
  Box box;
  uint32_t first = 0, count = 0;
  uint32_t depth = 1;  // the root's is 1
};

struct Builder {
  const std::vector<Box>& boxes;
  const std::vector<glm::vec3>& centroids;
  std::vector<uint32_t>& order;
  std::vector<BinNode>& nodes;
  uint32_t leaf_size;     // the most primitives a leaf holds
  float traversal_cost;   // a traversal step's cost in primitive tests
  uint32_t max_depth = 0;

  // Fills nodes[node] with the subtree over order[begin, end).
  void build(uint32_t node, uint32_t begin, uint32_t end, uint32_t depth) {
    max_depth = std::max(max_depth, depth);
    auto set = [&](const Box& b, uint32_t first, uint32_t count) { nodes[node] = {b, first, count, depth}; };
    const uint32_t n = end - begin;
    Box box, cbox;
    for (uint32_t i = begin; i < end; ++i) {
      box.grow(boxes[order[i]]);
      cbox.grow(centroids[order[i]]);
    }
    if (n <= 1) {
      set(box, begin, n);
      return;
    }
    glm::vec3 extent = cbox.hi - cbox.lo;
    int axis = extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
    uint32_t mid = begin + n / 2;
    // Levels left before the stack runs out: past this, median splits keep the
    // rest of the tree balanced, at most ceil(log2(n)) deeper.
    const bool near_limit = depth + uint32_t(std::ceil(std::log2(double(n)))) + 2 >= gpu::kBvhMaxDepth;
    if (extent[axis] > 0.0f && !near_limit) {
      // Binned SAH along the widest centroid axis.
      std::array<Box, kBins> bin_box;
      std::array<uint32_t, kBins> bin_count{};
      const float scale = kBins / extent[axis];
      auto bin_of = [&](uint32_t s) {
        // A centroid extent past FLT_MAX makes scale 0 and c - lo may be inf; a denormal one
        // makes scale inf: 0 * inf is NaN, and its cast to int undefined. NaN goes to bin 0.
        const float x = (centroids[s][axis] - cbox.lo[axis]) * scale;
        return x >= 0.0f ? std::min(kBins - 1, int(std::min(x, float(kBins)))) : 0;
      };
      for (uint32_t i = begin; i < end; ++i) {
        int b = bin_of(order[i]);
        bin_box[b].grow(boxes[order[i]]);
        ++bin_count[b];
      }
      std::array<float, kBins - 1> right_cost;
      Box acc;
      uint32_t count = 0;
      for (int b = kBins - 1; b > 0; --b) {
        acc.grow(bin_box[b]);
        count += bin_count[b];
        right_cost[b - 1] = count ? acc.area() * count : 0.0f;
      }
      acc = Box();
      count = 0;
      float best = std::numeric_limits<float>::infinity();
      int best_split = -1;
      for (int b = 0; b < kBins - 1; ++b) {
        acc.grow(bin_box[b]);
        count += bin_count[b];
        float cost = (count ? acc.area() * count : 0.0f) + right_cost[b];
        if (count > 0 && count < n && cost < best) {
          best = cost;
          best_split = b;
        }
      }
      // Relative to the node's area, a traversal step counted in primitive tests.
      const float leaf_cost = float(n), split_cost = traversal_cost + best / std::max(box.area(), 1e-30f);
      if (n <= leaf_size && (best_split < 0 || leaf_cost <= split_cost)) {
        set(box, begin, n);
        return;
      }
      if (best_split >= 0) {
        auto it = std::partition(order.begin() + begin, order.begin() + end,
                                 [&](uint32_t s) { return bin_of(s) <= best_split; });
        mid = uint32_t(it - order.begin());
      }
    } else if (n <= leaf_size) {
      set(box, begin, n);
      return;
    }
    if (mid == begin || mid == end || extent[axis] <= 0.0f || near_limit) {
      // No useful SAH split (equal centroids, or near the depth limit): the median.
      mid = begin + n / 2;
      std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                       [&](uint32_t a, uint32_t b) { return centroids[a][axis] < centroids[b][axis]; });
    }
    const uint32_t child = uint32_t(nodes.size());
    nodes.resize(nodes.size() + 2);
    set(box, child, 0);
    build(child, begin, mid, depth + 1);
    build(child + 1, mid, end, depth + 1);
  }
};

// A wide node before its boxes are compressed (compress_node).
struct WideNode {
  std::array<Box, 4> box;
  std::array<uint32_t, 4> child{};  // shared.h BvhNode; 0: no child
};

// The 4-wide tree from the binary one. A wide node takes a binary interior
// node's two children and opens interior ones among them, the shallowest
// first (the largest box among equals), until it has four: so every interior
// child of a wide node is at least two binary levels below it, and the wide
// tree at most half as deep (shared.h kBvhStackSize).
struct Collapser {
  const std::vector<BinNode>& bin;
  std::vector<WideNode>& wide;
  uint32_t max_depth = 0;

  static void set_slot(WideNode& w, int i, const Box& b, uint32_t ref) {
    w.box[i] = b;
    w.child[i] = ref;
  }
  // A slot with no child (shared.h BvhNode).
  static void set_empty(WideNode& w, int i) { set_slot(w, i, Box{}, 0); }

  // Fills wide[w] with the children of binary interior node b (or with b itself, a leaf root).
  void collapse(uint32_t w, uint32_t b, uint32_t depth) {
    max_depth = std::max(max_depth, depth);
    std::array<uint32_t, 4> kids;
    int n = 0;
    if (bin[b].count > 0) {
      kids[n++] = b;
    } else {
      kids[n++] = bin[b].first;
      kids[n++] = bin[b].first + 1;
    }
    while (n < 4) {
      int open = -1;
      for (int i = 0; i < n; ++i) {
        const BinNode &k = bin[kids[i]], *o = open < 0 ? nullptr : &bin[kids[open]];
        if (k.count == 0 && (!o || k.depth < o->depth || (k.depth == o->depth && k.box.area() > o->box.area())))
          open = i;
      }
      if (open < 0) break;
      const uint32_t c = kids[open];
      kids[open] = bin[c].first;
      kids[n++] = bin[c].first + 1;
    }
    std::array<uint32_t, 4> interior;  // the binary nodes behind the slots that are wide nodes
    const uint32_t first_child = uint32_t(wide.size());
    int interiors = 0;
    for (int i = 0; i < 4; ++i) {
      if (i >= n) {
        set_empty(wide[w], i);
      } else if (const BinNode& k = bin[kids[i]]; k.count > 0) {
        set_slot(wide[w], i, k.box, (k.first << 4) | k.count);
      } else {
        set_slot(wide[w], i, k.box, (first_child + interiors) << 4);
        interior[interiors++] = kids[i];
      }
    }
    wide.resize(wide.size() + interiors);  // after the writes to wide[w]: resize may move it
    for (int i = 0; i < interiors; ++i) collapse(first_child + i, interior[i], depth + 1);
  }
};

// Corner coordinate q of a node's grid: origin + q * scale, as the shader
// decodes it (q * scale is exact: q has 8 bits, scale is a power of two).
float grid_coordinate(float origin, uint32_t q, float scale) { return origin + float(q) * scale; }

// The byte of the grid's corner at or below v (down) or at or above it (up),
// checked in the decode's own arithmetic.
uint32_t quantize(float v, float origin, float scale, bool up) {
  const double x = (double(v) - double(origin)) / double(scale);
  int q = std::clamp(int(up ? std::ceil(x) : std::floor(x)), 0, 255);
  if (up)
    while (q < 255 && grid_coordinate(origin, uint32_t(q), scale) < v) ++q;
  else
    while (q > 0 && grid_coordinate(origin, uint32_t(q), scale) > v) --q;
  const float c = grid_coordinate(origin, uint32_t(q), scale);
  if (up ? !(c >= v) : !(c <= v)) throw std::logic_error("build_bvh: a box does not fit its node's grid");
  return uint32_t(q);
}

// A wide node with its children's boxes on an 8-bit grid over the node's box,
// each corner rounded outward (shared.h BvhNode): a grid step of a power of
// two, at least 1/254 of the box's extent, so that the upper corner's rounding
// up stays within 255 steps.
gpu::BvhNode compress_node(const WideNode& w) {
  Box all;
  for (int i = 0; i < 4; ++i)
    if (w.child[i] != 0) all.grow(w.box[i]);
  const glm::vec3 origin = w.child[0] || w.child[1] || w.child[2] || w.child[3] ? all.lo : glm::vec3(0.0f);
  gpu::BvhNode n{};
  glm::vec3 scale;
  uint32_t exponents = 0;
  for (int a = 0; a < 3; ++a) {
    const double extent = all.hi[a] > all.lo[a] ? double(all.hi[a]) - double(origin[a]) : 0.0;
    int e = extent > 0.0 ? int(std::ceil(std::log2(extent / 254.0))) : -126;
    while (std::ldexp(254.0, e) < extent) ++e;  // log2's rounding
    e = std::clamp(e, -126, 127);
    scale[a] = std::ldexp(1.0f, e);
    exponents |= uint32_t(e + 127) << (8 * a);
  }
  n.origin = glm::uvec4(std::bit_cast<uint32_t>(origin.x), std::bit_cast<uint32_t>(origin.y),
                        std::bit_cast<uint32_t>(origin.z), exponents);
  uint32_t bytes[6] = {};  // lo_x, hi_x, lo_y, hi_y, lo_z, hi_z
  for (int i = 0; i < 4; ++i) {
    if (w.child[i] == 0) continue;
    for (int a = 0; a < 3; ++a) {
      bytes[2 * a] |= quantize(w.box[i].lo[a], origin[a], scale[a], false) << (8 * i);
      bytes[2 * a + 1] |= quantize(w.box[i].hi[a], origin[a], scale[a], true) << (8 * i);
    }
  }
  n.q_xy = glm::uvec4(bytes[0], bytes[1], bytes[2], bytes[3]);
  n.q_z = glm::uvec4(bytes[4], bytes[5], 0u, 0u);
  n.child = glm::uvec4(w.child[0], w.child[1], w.child[2], w.child[3]);
  return n;
}

// The shader's intersect_sphere (intersect.glsl), in the same stable form.
float intersect_sphere(glm::vec3 o, glm::vec3 d, glm::vec3 c, float r, float t_min, float t_max) {
  glm::vec3 f = o - c;
  float b = glm::dot(f, d);
  glm::vec3 l = f - b * d;
  float r2 = r * r;
  float disc = r2 - glm::dot(l, l);
  if (disc < 0.0f) return std::numeric_limits<float>::infinity();
  float cc = glm::dot(f, f) - r2;
  float q = -b - (b >= 0.0f ? std::sqrt(disc) : -std::sqrt(disc));
  float t0 = cc / q, t1 = q;
  float near_t = std::min(t0, t1), far_t = std::max(t0, t1);
  if (near_t > t_min && near_t < t_max) return near_t;
  if (far_t > t_min && far_t < t_max) return far_t;
  return std::numeric_limits<float>::infinity();
}

constexpr float kBoxExitSlack = 1.0000004f;  // trace.glsl intersect_boxes

// The shader's box test (trace.glsl intersect_boxes): the entry distance into
// child slot i's box, or infinity.
float intersect_box(const gpu::BvhNode& n, int i, glm::vec3 o, glm::vec3 inv_d, float t_max) {
  if (n.child[i] == 0) return std::numeric_limits<float>::infinity();
  glm::vec3 lo, hi;
  child_box(n, i, lo, hi);
  glm::vec3 t0 = (lo - o) * inv_d, t1 = (hi - o) * inv_d;
  glm::vec3 tn = glm::min(t0, t1), tf = glm::max(t0, t1);
  float enter = std::max(std::max(tn.x, tn.y), std::max(tn.z, 0.0f));
  // Widened by 1 + 2 gamma(3) (pbrt's bound on the slabs' rounding): a ray
  // through a box's corner, where a mesh vertex is, must not miss the box.
  float exit = std::min(std::min(tf.x, tf.y), std::min(tf.z, t_max)) * kBoxExitSlack;
  return enter <= exit ? enter : std::numeric_limits<float>::infinity();
}

// The hierarchy over primitives given by their boxes and centroids.
Bvh build_over(const std::vector<Box>& boxes, const std::vector<glm::vec3>& centroids, uint32_t leaf_size,
               float traversal_cost) {
  const auto t0 = std::chrono::steady_clock::now();
  Bvh bvh;
  const size_t n = boxes.size();
  bvh.order.resize(n);
  for (uint32_t i = 0; i < bvh.order.size(); ++i) bvh.order[i] = i;
  if (n == 0) {
    // No primitive (a scene of planes with --scene-layout bvh): a root with no child.
    bvh.nodes = {compress_node(WideNode{})};
    bvh.depth = bvh.binary_depth = 1;
    return bvh;
  }
  std::vector<BinNode> bin;
  bin.reserve(2 * n + 1);
  bin.resize(1);
  Builder b{boxes, centroids, bvh.order, bin, leaf_size, traversal_cost};
  b.build(0, 0, uint32_t(n), 1);
  std::vector<WideNode> wide(1);
  Collapser c{bin, wide};
  c.collapse(0, 0, 1);
  bvh.nodes.resize(wide.size());
  for (size_t i = 0; i < wide.size(); ++i) bvh.nodes[i] = compress_node(wide[i]);
  bvh.lo = bin[0].box.lo;
  bvh.hi = bin[0].box.hi;
  bvh.depth = c.max_depth;
  bvh.binary_depth = b.max_depth;
  if (bvh.depth > gpu::kBvhWideDepth) throw std::logic_error("build_bvh: the wide tree is deeper than the stack allows");
  bvh.build_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return bvh;
}

// The shader's watertight ray/triangle test (trace.glsl intersect_triangle,
// Woop, Benthin and Wald 2013), step for step: the distance in (0, t_max), or
// infinity; b the barycentric weights of the three corners.
float intersect_triangle(glm::vec3 o, glm::vec3 d, const Triangle& tri, float t_max, glm::vec3* b = nullptr) {
  const glm::vec3 ad = glm::abs(d);
  const int kz = ad.x > ad.y ? (ad.x > ad.z ? 0 : 2) : (ad.y > ad.z ? 1 : 2);
  auto perm = [kz](glm::vec3 v) {
    return kz == 0 ? glm::vec3(v.y, v.z, v.x) : (kz == 1 ? glm::vec3(v.z, v.x, v.y) : v);
  };
  const glm::vec3 dp = perm(d);
  const glm::vec3 S(-dp.x / dp.z, -dp.y / dp.z, 1.0f / dp.z);
  glm::vec3 A = perm(tri.p[0] - o), B = perm(tri.p[1] - o), C = perm(tri.p[2] - o);
  A.x += S.x * A.z, A.y += S.y * A.z;
  B.x += S.x * B.z, B.y += S.y * B.z;
  C.x += S.x * C.z, C.y += S.y * C.z;
  const float inf = std::numeric_limits<float>::infinity();
  const float e0 = B.x * C.y - B.y * C.x, e1 = C.x * A.y - C.y * A.x, e2 = A.x * B.y - A.y * B.x;
  if ((e0 < 0 || e1 < 0 || e2 < 0) && (e0 > 0 || e1 > 0 || e2 > 0)) return inf;
  const float det = e0 + e1 + e2;
  if (det == 0) return inf;
  const float T = e0 * (A.z * S.z) + e1 * (B.z * S.z) + e2 * (C.z * S.z);
  const float t = T / det;
  if (!(t > 0.0f && t < t_max)) return inf;
  if (b) *b = glm::vec3(e0, e1, e2) / det;
  return t;
}

// Defined below.
template <typename Leaf>
CpuHit closest_bvh(const Bvh& bvh, glm::vec3 o, glm::vec3 d, float t_max, Leaf leaf);
template <typename Leaf>
bool any_bvh(const Bvh& bvh, glm::vec3 o, glm::vec3 d, float t_max, Leaf leaf);

}  // namespace

void child_box(const gpu::BvhNode& n, int i, glm::vec3& lo, glm::vec3& hi) {
  const glm::vec3 origin(std::bit_cast<float>(n.origin.x), std::bit_cast<float>(n.origin.y),
                         std::bit_cast<float>(n.origin.z));
  const uint32_t lo_bytes[3] = {n.q_xy.x, n.q_xy.z, n.q_z.x}, hi_bytes[3] = {n.q_xy.y, n.q_xy.w, n.q_z.y};
  for (int a = 0; a < 3; ++a) {
    const float scale = std::bit_cast<float>(((n.origin.w >> (8 * a)) & 0xffu) << 23);
    lo[a] = grid_coordinate(origin[a], (lo_bytes[a] >> (8 * i)) & 0xffu, scale);
    hi[a] = grid_coordinate(origin[a], (hi_bytes[a] >> (8 * i)) & 0xffu, scale);
  }
}

Bvh build_bvh(const std::vector<SphereObject>& spheres) {
  std::vector<Box> boxes(spheres.size());
  std::vector<glm::vec3> centroids(spheres.size());
  for (size_t i = 0; i < spheres.size(); ++i) {
    boxes[i].lo = spheres[i].center - glm::vec3(spheres[i].radius);
    boxes[i].hi = spheres[i].center + glm::vec3(spheres[i].radius);
    centroids[i] = spheres[i].center;
  }
  // A traversal step costs about one sphere test.
  return build_over(boxes, centroids, gpu::kBvhLeafSize, 1.0f);
}

Bvh build_bvh(const std::vector<Triangle>& triangles) {
  std::vector<Box> boxes(triangles.size());
  std::vector<glm::vec3> centroids(triangles.size());
  for (size_t i = 0; i < triangles.size(); ++i) {
    for (const glm::vec3& p : triangles[i].p) boxes[i].grow(p);
    centroids[i] = 0.5f * (boxes[i].lo + boxes[i].hi);
    // Padded by a few ulps of the box's coordinates: the watertight test finds
    // a ray that passes a vertex by a rounding error, which the slab test of a
    // box with that vertex on its corner may not (a box ray is not sheared).
    const glm::vec3 pad = 4e-7f * glm::max(glm::abs(boxes[i].lo), glm::abs(boxes[i].hi)) + 1e-30f;
    boxes[i].lo -= pad;
    boxes[i].hi += pad;
  }
  return build_over(boxes, centroids, gpu::kBvhTriangleLeafSize, kTriangleTraversalCost);
}

CpuHit closest_sphere_brute(const std::vector<SphereObject>& spheres, glm::vec3 o, glm::vec3 d, float t_max) {
  CpuHit h;
  h.t = t_max;
  for (size_t i = 0; i < spheres.size(); ++i) {
    float t = intersect_sphere(o, d, spheres[i].center, spheres[i].radius, 0.0f, h.t);
    if (t < h.t) {
      h.t = t;
      h.sphere = int(i);
    }
  }
  if (h.sphere < 0) h.t = 0;
  return h;
}

namespace {

template <typename Leaf>
CpuHit closest_bvh(const Bvh& bvh, glm::vec3 o, glm::vec3 d, float t_max, Leaf leaf) {
  // trace.glsl's traversal, step for step: a node carried as its reference
  // (first << 4 | count) and entry distance; a turn does a leaf, the pop after
  // it and an interior node, whose four children are tested from it, sorted
  // by entry distance, the nearest visited next and the others pushed
  // farthest first, skipped when popped behind the closest hit.
  CpuHit h;
  h.t = t_max;
  const glm::vec3 inv_d = 1.0f / d;
  const float inf = std::numeric_limits<float>::infinity();
  if (bvh.nodes.empty()) return CpuHit{};
  uint32_t stack[gpu::kBvhStackSize];
  float stack_t[gpu::kBvhStackSize];
  uint32_t sp = 0;
  uint32_t ref = 0;  // the root, an interior node
  float t_ref = 0;
  for (;;) {
    uint32_t first = ref >> 4, count = ref & 15u;
    if (count > 0 && t_ref < h.t) {  // a leaf
      for (uint32_t k = first; k < first + count; ++k) {
        float t = leaf(k, h.t);
        if (t < h.t) {
          h.t = t;
          h.sphere = int(bvh.order[k]);
        }
      }
      t_ref = inf;
    }
    if (!(t_ref < h.t)) {  // done or culled: the next from the stack, in the same turn
      if (sp == 0) break;
      --sp;
      ref = stack[sp];
      t_ref = stack_t[sp];
      first = ref >> 4;
      count = ref & 15u;
    }
    if (count == 0 && t_ref < h.t) {  // an interior node
      const gpu::BvhNode& n = bvh.nodes[first];
      float t[4];
      uint32_t r[4];
      for (int i = 0; i < 4; ++i) {
        t[i] = intersect_box(n, i, o, inv_d, h.t);
        r[i] = n.child[i];
      }
      auto order = [&](int a, int b) {  // the shader's sorting network
        if (t[b] < t[a]) {
          std::swap(t[a], t[b]);
          std::swap(r[a], r[b]);
        }
      };
      order(0, 1), order(2, 3), order(0, 2), order(1, 3), order(1, 2);
      for (int i = 3; i >= 1; --i)
        if (t[i] != inf) {
          stack[sp] = r[i];
          stack_t[sp++] = t[i];
        }
      ref = r[0];
      t_ref = t[0];  // inf when all miss: the next turn pops
    }
  }
  if (h.sphere < 0) h.t = 0;
  return h;
}

template <typename Leaf>
bool any_bvh(const Bvh& bvh, glm::vec3 o, glm::vec3 d, float t_max, Leaf leaf) {
  // trace.glsl's sphere_blocks_bvh: closest_sphere_bvh's turn without the
  // ordering; a node pushes the children it enters but the first, and when
  // it enters no first child, the last push is the next node, popped in place.
  const glm::vec3 inv_d = 1.0f / d;
  const float inf = std::numeric_limits<float>::infinity();
  uint32_t stack[gpu::kBvhStackSize];
  uint32_t sp = 0;
  uint32_t ref = 0;
  bool visit = true;
  for (;;) {
    uint32_t first = ref >> 4, count = ref & 15u;
    if (visit && count > 0) {
      for (uint32_t k = first; k < first + count; ++k) {
        if (leaf(k, t_max) != inf) return true;
      }
      visit = false;
    }
    if (!visit) {
      if (sp == 0) break;
      ref = stack[--sp];
      first = ref >> 4;
      count = ref & 15u;
      visit = true;
    }
    if (count == 0) {
      const gpu::BvhNode& n = bvh.nodes[first];
      bool hit[4];
      for (int i = 0; i < 4; ++i) hit[i] = intersect_box(n, i, o, inv_d, t_max) != inf;
      for (int i = 3; i >= 1; --i)
        if (hit[i]) stack[sp++] = n.child[i];
      visit = hit[0] || hit[1] || hit[2] || hit[3];
      if (hit[0])
        ref = n.child[0];
      else if (visit)
        ref = stack[--sp];
    }
  }
  return false;
}

}  // namespace

CpuHit closest_sphere_bvh(const Bvh& bvh, const std::vector<SphereObject>& spheres, glm::vec3 o, glm::vec3 d,
                          float t_max) {
  return closest_bvh(bvh, o, d, t_max, [&](uint32_t k, float t) {
    const SphereObject& s = spheres[bvh.order[k]];
    return intersect_sphere(o, d, s.center, s.radius, 0.0f, t);
  });
}

bool any_sphere_bvh(const Bvh& bvh, const std::vector<SphereObject>& spheres, glm::vec3 o, glm::vec3 d, float t_max) {
  return any_bvh(bvh, o, d, t_max, [&](uint32_t k, float t) {
    const SphereObject& s = spheres[bvh.order[k]];
    return intersect_sphere(o, d, s.center, s.radius, 0.0f, t);
  });
}

CpuHit closest_triangle_brute(const std::vector<Triangle>& triangles, glm::vec3 o, glm::vec3 d, float t_max) {
  CpuHit h;
  h.t = t_max;
  for (size_t i = 0; i < triangles.size(); ++i) {
    float t = intersect_triangle(o, d, triangles[i], h.t);
    if (t < h.t) {
      h.t = t;
      h.sphere = int(i);
    }
  }
  if (h.sphere < 0) h.t = 0;
  return h;
}

CpuHit closest_triangle_bvh(const Bvh& bvh, const std::vector<Triangle>& triangles, glm::vec3 o, glm::vec3 d,
                            float t_max) {
  return closest_bvh(bvh, o, d, t_max,
                     [&](uint32_t k, float t) { return intersect_triangle(o, d, triangles[bvh.order[k]], t); });
}

bool any_triangle_bvh(const Bvh& bvh, const std::vector<Triangle>& triangles, glm::vec3 o, glm::vec3 d, float t_max) {
  return any_bvh(bvh, o, d, t_max,
                 [&](uint32_t k, float t) { return intersect_triangle(o, d, triangles[bvh.order[k]], t); });
}

}  // namespace ag
