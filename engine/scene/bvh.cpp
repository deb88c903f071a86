#include "scene/bvh.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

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

float bits_to_float(uint32_t u) {
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
uint32_t float_to_bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

constexpr int kBins = 16;

struct Builder {
  const std::vector<Box>& boxes;
  const std::vector<glm::vec3>& centroids;
  std::vector<uint32_t>& order;
  std::vector<gpu::BvhNode>& nodes;
  uint32_t max_depth = 0;

  void set(uint32_t node, const Box& b, uint32_t first, uint32_t count) {
    nodes[node].lo = glm::vec4(b.lo, bits_to_float(first));
    nodes[node].hi = glm::vec4(b.hi, bits_to_float(count));
  }

  // Fills nodes[node] with the subtree over order[begin, end).
  void build(uint32_t node, uint32_t begin, uint32_t end, uint32_t depth) {
    max_depth = std::max(max_depth, depth);
    const uint32_t n = end - begin;
    Box box, cbox;
    for (uint32_t i = begin; i < end; ++i) {
      box.grow(boxes[order[i]]);
      cbox.grow(centroids[order[i]]);
    }
    if (n <= 1) {
      set(node, box, begin, n);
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
      // Relative to the node's area: a traversal step costs about one sphere test.
      const float leaf_cost = float(n), split_cost = 1.0f + best / std::max(box.area(), 1e-30f);
      if (n <= gpu::kBvhLeafSize && (best_split < 0 || leaf_cost <= split_cost)) {
        set(node, box, begin, n);
        return;
      }
      if (best_split >= 0) {
        auto it = std::partition(order.begin() + begin, order.begin() + end,
                                 [&](uint32_t s) { return bin_of(s) <= best_split; });
        mid = uint32_t(it - order.begin());
      }
    } else if (n <= gpu::kBvhLeafSize) {
      set(node, box, begin, n);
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
    set(node, box, child, 0);
    build(child, begin, mid, depth + 1);
    build(child + 1, mid, end, depth + 1);
  }
};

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

// The shader's box test (trace.glsl): the entry distance, or infinity.
float intersect_box(const gpu::BvhNode& n, glm::vec3 o, glm::vec3 inv_d, float t_max) {
  glm::vec3 t0 = (glm::vec3(n.lo) - o) * inv_d, t1 = (glm::vec3(n.hi) - o) * inv_d;
  glm::vec3 tn = glm::min(t0, t1), tf = glm::max(t0, t1);
  float enter = std::max(std::max(tn.x, tn.y), std::max(tn.z, 0.0f));
  float exit = std::min(std::min(tf.x, tf.y), std::min(tf.z, t_max));
  return enter <= exit ? enter : std::numeric_limits<float>::infinity();
}

}  // namespace

Bvh build_bvh(const std::vector<SphereObject>& spheres) {
  const auto t0 = std::chrono::steady_clock::now();
  Bvh bvh;
  std::vector<Box> boxes(spheres.size());
  std::vector<glm::vec3> centroids(spheres.size());
  for (size_t i = 0; i < spheres.size(); ++i) {
    boxes[i].lo = spheres[i].center - glm::vec3(spheres[i].radius);
    boxes[i].hi = spheres[i].center + glm::vec3(spheres[i].radius);
    centroids[i] = spheres[i].center;
  }
  bvh.order.resize(spheres.size());
  for (uint32_t i = 0; i < bvh.order.size(); ++i) bvh.order[i] = i;
  bvh.nodes.reserve(2 * spheres.size() + 1);
  bvh.nodes.resize(1);
  if (spheres.empty()) {
    // No sphere (a scene of planes with --scene-layout bvh): a root whose box
    // no ray enters, as the traversals test the root first. The empty Box
    // would not do: the slab test reads lo = +inf, hi = -inf as all of space,
    // and a count of 0 makes the root an interior node with children 0 and 1,
    // a loop past the end of the array.
    const float inf = std::numeric_limits<float>::infinity();
    bvh.nodes[0].lo = glm::vec4(inf, inf, inf, bits_to_float(0));
    bvh.nodes[0].hi = glm::vec4(inf, inf, inf, bits_to_float(0));
    bvh.depth = 1;
    return bvh;
  }
  Builder b{boxes, centroids, bvh.order, bvh.nodes};
  b.build(0, 0, uint32_t(spheres.size()), 1);
  bvh.depth = b.max_depth;
  bvh.build_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return bvh;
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

CpuHit closest_sphere_bvh(const Bvh& bvh, const std::vector<SphereObject>& spheres, glm::vec3 o, glm::vec3 d,
                          float t_max) {
  // trace.glsl's traversal, step for step: a node carried as its first child
  // or sphere and its count (bvh_ref: first << 4 | count, never read again);
  // a turn does a leaf, the pop after it and an interior node, whose children
  // are tested from it, the nearer visited next and the other pushed with its
  // entry distance, skipped when popped behind the closest hit.
  CpuHit h;
  h.t = t_max;
  const glm::vec3 inv_d = 1.0f / d;
  const float inf = std::numeric_limits<float>::infinity();
  auto ref_of = [](const gpu::BvhNode& n) { return (float_to_bits(n.lo.w) << 4) | float_to_bits(n.hi.w); };
  if (bvh.nodes.empty()) return CpuHit{};
  uint32_t stack[gpu::kBvhMaxDepth];
  float stack_t[gpu::kBvhMaxDepth];
  uint32_t sp = 0;
  uint32_t ref = ref_of(bvh.nodes[0]);
  float t_ref = intersect_box(bvh.nodes[0], o, inv_d, h.t);
  for (;;) {
    uint32_t first = ref >> 4, count = ref & 15u;
    if (count > 0 && t_ref < h.t) {  // a leaf
      for (uint32_t k = first; k < first + count; ++k) {
        const SphereObject& s = spheres[bvh.order[k]];
        float t = intersect_sphere(o, d, s.center, s.radius, 0.0f, h.t);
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
      const gpu::BvhNode &na = bvh.nodes[first], &nb = bvh.nodes[first + 1];
      float ta = intersect_box(na, o, inv_d, h.t);
      float tb = intersect_box(nb, o, inv_d, h.t);
      uint32_t a = ref_of(na), b = ref_of(nb);
      if (tb < ta) {
        std::swap(ta, tb);
        std::swap(a, b);
      }
      if (tb != inf) {
        stack[sp] = b;
        stack_t[sp++] = tb;
      }
      ref = a;
      t_ref = ta;  // inf when both miss: the next turn pops
    }
  }
  if (h.sphere < 0) h.t = 0;
  return h;
}

}  // namespace ag
