// trace.glsl: the path tracer both tracing stages share: the raytrace stage
// (raytrace.comp, every pixel) and the extra-sample stage (extra.comp, the
// pixels that lost their history). The scene's sizes and features as
// specialisation constants, the frame and scene blocks, the ray counters,
// intersection, light sampling and trace_path. Needs shared.h, random.glsl,
// intersect.glsl and scatter.glsl; includes chain.glsl.

// Scene sizes as constants: llvmpipe unrolls the loops and drops empty ones.
layout(constant_id = kSpecSphereCount) const uint kSphereCount = 1;
layout(constant_id = kSpecPlaneCount) const uint kPlaneCount = 1;
layout(constant_id = kSpecMaxDepth) const uint kMaxDepth = 8;
layout(constant_id = kSpecSpp) const uint kSpp = 1;
layout(constant_id = kSpecFeatures) const uint kFeatures = kFeatureAll;
layout(constant_id = kSpecLightCount) const uint kLightCount = 0;
layout(constant_id = kSpecBlockTriangles) const uint kBlockTriangles = 0;

bool has(uint feature) { return (kFeatures & feature) != 0u; }

layout(std140, binding = kRtBindingFrame) uniform FrameBlock { FrameUniforms u; };
layout(std140, binding = kRtBindingScene) uniform SceneBlock { SceneUniforms scene; };
layout(std430, binding = kRtBindingRayCount) buffer RayCountBlock { uint ray_count[kRayCounts]; };  // with kFeatureCountRays
uint rays[kRayCounts] = uint[kRayCounts](0u, 0u, 0u);  // this invocation's, with kFeatureCountRays
void count_ray(uint kind) {
  if (has(kFeatureCountRays)) rays[kind] += 1u;
}

const bool kLargeScene = (kFeatures & kFeatureBvh) != 0u;
#include "scene_access.glsl"
#include "chain.glsl"

struct Hit {
  float t;
  vec3 p;        // on the surface (re-projected onto it, see closest_hit)
  vec3 n;        // geometric normal, outward (a triangle's: its front face's, shared.h Emitter)
  vec3 ns;       // shading normal, on n's side: a smooth mesh's interpolated one, else n
  float scale;   // magnitude of the coordinates that produced p, for the spawn offset
  uint material;
  uint object;   // sphere i: i + 1, plane j: kObjectPlane | j, triangle k: kObjectTriangle | k (shared.h)
};

// min and max as a compare and a select, std::min and std::max of the CPU
// mirror (bvh.cpp), NaN cases included: llvmpipe lowers GLSL's min and max
// with IEEE NaN rules, three instructions each on x86 (min, an unordered
// compare, a blend), where this is one (minps, maxps).
vec4 min_sel(vec4 a, vec4 b) { return mix(a, b, lessThan(b, a)); }
vec4 max_sel(vec4 a, vec4 b) { return mix(a, b, lessThan(a, b)); }

// A word of a node's children's bytes (shared.h BvhNode), one child a component.
vec4 child_bytes(uint w) { return vec4(uvec4(w, w >> 8u, w >> 16u, w >> 24u) & 0xffu); }

// The entry distances of the ray into a node's four child boxes (slabs), one
// a component, kInfinity where it misses or enters past t_max or the slot is
// empty. The boxes decoded as engine/scene/bvh.cpp's child_box does.
vec4 intersect_boxes(BvhNode n, vec3 o, vec3 inv_d, float t_max) {
  vec3 p = uintBitsToFloat(n.origin.xyz);
  vec3 s = uintBitsToFloat(((uvec3(n.origin.w) >> uvec3(0u, 8u, 16u)) & 0xffu) << 23u);  // 2^(e - 127)
  vec4 tx0 = (p.x + child_bytes(n.q_xy.x) * s.x - o.x) * inv_d.x, tx1 = (p.x + child_bytes(n.q_xy.y) * s.x - o.x) * inv_d.x;
  vec4 ty0 = (p.y + child_bytes(n.q_xy.z) * s.y - o.y) * inv_d.y, ty1 = (p.y + child_bytes(n.q_xy.w) * s.y - o.y) * inv_d.y;
  vec4 tz0 = (p.z + child_bytes(n.q_z.x) * s.z - o.z) * inv_d.z, tz1 = (p.z + child_bytes(n.q_z.y) * s.z - o.z) * inv_d.z;
  vec4 enter = max_sel(max_sel(min_sel(tx0, tx1), min_sel(ty0, ty1)), max_sel(min_sel(tz0, tz1), vec4(0.0)));
  // Widened by 1 + 2 gamma(3) (pbrt's bound on the slabs' rounding): a ray
  // through a box's corner, where a mesh vertex is, must not miss the box.
  vec4 exit = min_sel(min_sel(max_sel(tx0, tx1), max_sel(ty0, ty1)), min_sel(max_sel(tz0, tz1), vec4(t_max))) *
              1.0000004;
  vec4 t = mix(vec4(kInfinity), enter, lessThanEqual(enter, exit));
  return mix(t, vec4(kInfinity), equal(n.child, uvec4(0u)));
}

// Orders children a and b of a node by entry distance (a step of a sorting network).
void order_children(inout float ta, inout float tb, inout uint ra, inout uint rb) {
  bool swap = tb < ta;
  float t = swap ? tb : ta;
  uint r = swap ? rb : ra;
  tb = swap ? ta : tb;
  rb = swap ? ra : rb;
  ta = t;
  ra = r;
}

// The watertight ray/triangle test (Woop, Benthin and Wald 2013, as in pbrt):
// the ray's dominant axis becomes z and the triangle is sheared so the ray is
// the z axis; the signed areas of the edges about the origin then decide, and
// an edge two triangles share gives both the same value with opposite signs
// (computed in the same order, without contraction: `precise`), so no ray
// passes between them. TriRay is the per-ray part.
struct TriRay {
  uint kz;  // the axis of d's largest component
  vec3 s;   // the shear: -d.x / d.z, -d.y / d.z, 1 / d.z in the permuted axes
};
vec3 permute_axes(vec3 v, uint kz) { return kz == 0u ? v.yzx : (kz == 1u ? v.zxy : v); }
TriRay tri_ray(vec3 d) {
  vec3 a = abs(d);
  uint kz = a.x > a.y ? (a.x > a.z ? 0u : 2u) : (a.y > a.z ? 1u : 2u);
  vec3 dp = permute_axes(d, kz);
  return TriRay(kz, vec3(-dp.x / dp.z, -dp.y / dp.z, 1.0 / dp.z));
}
// The distance in (0, t_max), or kInfinity; b: the weights of p1 and p2.
// engine/scene/bvh.cpp intersect_triangle is the CPU mirror, step for step.
float intersect_triangle(vec3 o, TriRay r, vec3 p0, vec3 p1, vec3 p2, float t_max, out vec2 b) {
  precise vec3 A = permute_axes(p0 - o, r.kz), B = permute_axes(p1 - o, r.kz), C = permute_axes(p2 - o, r.kz);
  precise float ax = A.x + r.s.x * A.z, ay = A.y + r.s.y * A.z;
  precise float bx = B.x + r.s.x * B.z, by = B.y + r.s.y * B.z;
  precise float cx = C.x + r.s.x * C.z, cy = C.y + r.s.y * C.z;
  precise float e0 = bx * cy - by * cx, e1 = cx * ay - cy * ax, e2 = ax * by - ay * bx;
  b = vec2(0.0);
  if ((e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0)) return kInfinity;
  precise float det = e0 + e1 + e2;
  if (det == 0.0) return kInfinity;
  precise float T = e0 * (A.z * r.s.z) + e1 * (B.z * r.s.z) + e2 * (C.z * r.s.z);
  float t = T / det;
  if (!(t > 0.0 && t < t_max)) return kInfinity;
  b = vec2(e1, e2) / det;
  return t;
}

// A node as the traversal carries it: its reference, first << 4 | count
// (shared.h BvhNode), and its entry distance. The nearest primitive of one
// kind (kPrimSphere or kPrimTriangle, a constant: the other kind's code
// folds away) through its BVH (a large scene): a node's four children are
// tested from it, sorted by entry distance, the nearest visited next and the
// others pushed, farthest first, each with its distance, and skipped when
// popped behind the nearest hit so far. One loop whose turn does a leaf (its
// primitives unrolled), the pop after it and an interior node: llvmpipe runs
// a loop until its last lane is done, and both sides of a branch whenever its
// lanes disagree, so nested loops (a leaf's primitives, the pops) would keep
// every lane waiting for the slowest at each level, and a turn of either a
// leaf or a node would cost both. A push is a branch of its own: llvmpipe
// writes a private array lane by lane, and skips a branch no lane takes,
// which the pushes of the third and fourth children nearly always are (a ray
// enters one or two of four sibling boxes; 1.16x against writing every
// slot). The same closest hits as brute force on the CPU
// (engine/scene/bvh.cpp, tested) and on the device (the two layouts give the
// same bytes, tested). best_cr: a sphere's centre and radius, or a
// triangle's weights of p1 and p2 in xy.
// Whether the ray may enter the tree of this kind before t_max: its root's box
// (SceneUniforms.tree_bounds), from the block. It contains every box of the
// tree and the slab arithmetic is monotonic, so no ray a node would accept is
// turned away (NaN, a ray in a face's plane, is never turned away).
bool may_enter_tree(uint kind, vec3 o, vec3 inv_d, float t_max) {
  vec3 lo = scene.tree_bounds[2u * kind].xyz, hi = scene.tree_bounds[2u * kind + 1u].xyz;
  vec3 t0 = (lo - o) * inv_d, t1 = (hi - o) * inv_d;
  vec3 tn = mix(t0, t1, lessThan(t1, t0)), tf = mix(t0, t1, lessThan(t0, t1));
  float enter = max(max(tn.x, tn.y), max(tn.z, 0.0));
  float exit = min(min(tf.x, tf.y), min(tf.z, t_max)) * 1.0000004;
  return !(enter > exit);
}

void closest_bvh(uint kind, vec3 o, vec3 d, inout float best_t, inout vec4 best_cr, inout uint best_object) {
  vec3 inv_d = 1.0 / d;
  if (!may_enter_tree(kind, o, inv_d, best_t)) return;
  TriRay tr = TriRay(2u, vec3(0.0));
  if (kind == kPrimTriangle) tr = tri_ray(d);
  uint stack[kBvhStackSize];
  float stack_t[kBvhStackSize];
  uint sp = 0u;
  uint ref = 0u;  // the root, an interior node
  float t_ref = 0.0;
  while (true) {
    uint first = ref >> 4u, count = ref & 15u;
    if (count > 0u && t_ref < best_t) {
      for (uint j = 0u; j < (kind == kPrimTriangle ? kBvhTriangleLeafSize : kBvhLeafSize); ++j) {
        if (j < count) {
          uint k = first + j;
          if (kind == kPrimTriangle) {
            Triangle tri = triangle_at(k);
            vec2 b;
            float t = intersect_triangle(o, tr, tri.p0.xyz, tri.p1.xyz, tri.p2.xyz, best_t, b);
            if (t < best_t) {
              best_t = t;
              best_cr = vec4(b, 0.0, 0.0);
              best_object = kObjectTriangle | k;
            }
          } else {
            vec4 cr = sphere_geometry(k);
            float t = intersect_sphere(o, d, cr.xyz, cr.w, 0.0, best_t);
            if (t < best_t) {
              best_t = t;
              best_cr = cr;
              best_object = k + 1u;
            }
          }
        }
      }
      t_ref = kInfinity;  // done
    }
    if (!(t_ref < best_t)) {
      if (sp == 0u) break;
      --sp;
      ref = stack[sp];
      t_ref = stack_t[sp];
      first = ref >> 4u;
      count = ref & 15u;
    }
    if (count == 0u && t_ref < best_t) {
      BvhNode n = bvh_node(kind, first);
      vec4 t = intersect_boxes(n, o, inv_d, best_t);
      uvec4 r = n.child;
      order_children(t.x, t.y, r.x, r.y);
      order_children(t.z, t.w, r.z, r.w);
      order_children(t.x, t.z, r.x, r.z);
      order_children(t.y, t.w, r.y, r.w);
      order_children(t.y, t.z, r.y, r.z);
      if (t.w != kInfinity) {
        stack[sp] = r.w;
        stack_t[sp] = t.w;
        ++sp;
      }
      if (t.z != kInfinity) {
        stack[sp] = r.z;
        stack_t[sp] = t.z;
        ++sp;
      }
      if (t.y != kInfinity) {
        stack[sp] = r.y;
        stack_t[sp] = t.y;
        ++sp;
      }
      ref = r.x;
      t_ref = t.x;  // kInfinity when all miss: the next turn pops
    }
  }
}

// Whether any primitive of one kind lies along the ray before t_max:
// closest_bvh's traversal without the ordering, stopping at the first hit.
bool blocks_bvh(uint kind, vec3 o, vec3 d, float t_max) {
  vec3 inv_d = 1.0 / d;
  if (!may_enter_tree(kind, o, inv_d, t_max)) return false;
  TriRay tr = TriRay(2u, vec3(0.0));
  if (kind == kPrimTriangle) tr = tri_ray(d);
  uint stack[kBvhStackSize];
  uint sp = 0u;
  uint ref = 0u;
  bool visit = true;
  while (true) {
    uint first = ref >> 4u, count = ref & 15u;
    if (visit && count > 0u) {
      for (uint j = 0u; j < (kind == kPrimTriangle ? kBvhTriangleLeafSize : kBvhLeafSize); ++j) {
        if (j < count) {
          if (kind == kPrimTriangle) {
            Triangle tri = triangle_at(first + j);
            vec2 b;
            if (intersect_triangle(o, tr, tri.p0.xyz, tri.p1.xyz, tri.p2.xyz, t_max, b) != kInfinity) return true;
          } else {
            vec4 cr = sphere_geometry(first + j);
            if (intersect_sphere(o, d, cr.xyz, cr.w, 0.0, t_max) != kInfinity) return true;
          }
        }
      }
      visit = false;
    }
    if (!visit) {
      if (sp == 0u) break;
      --sp;
      ref = stack[sp];
      first = ref >> 4u;
      count = ref & 15u;
      visit = true;
    }
    if (count == 0u) {
      BvhNode n = bvh_node(kind, first);
      bvec4 hit = notEqual(intersect_boxes(n, o, inv_d, t_max), vec4(kInfinity));
      uvec4 r = n.child;
      // Visit the first child entered; push the others entered.
      if (hit.w) stack[sp++] = r.w;
      if (hit.z) stack[sp++] = r.z;
      if (hit.y) stack[sp++] = r.y;
      // When x is not entered, the last push is the next: pop it in place.
      visit = any(hit);
      if (hit.x) {
        ref = r.x;
      } else if (visit) {
        --sp;
        ref = stack[sp];
      }
    }
  }
  return false;
}

// A mesh triangle's surface at weights b (of p1, p2): the point, the face
// normal, the shading normal (interpolated where the triangle is smooth,
// turned to the face normal's side), the coordinate scale and the material.
void triangle_surface(uint k, vec2 b, inout Hit h) {
  Triangle tri = triangle_at(k);
  h.p = (1.0 - b.x - b.y) * tri.p0.xyz + b.x * tri.p1.xyz + b.y * tri.p2.xyz;
  h.n = normalize(cross(tri.p1.xyz - tri.p0.xyz, tri.p2.xyz - tri.p0.xyz));
  h.ns = triangle_shading_normal(k, tri, b, h.n);
  h.scale = triangle_scale(tri);
  h.material = floatBitsToUint(tri.p0.w);
}

// Nearest hit along the ray; false for the sky. The winning object's geometry
// is carried out of the loop in registers (and a small scene's material too):
// from the uniform block, reading it afterwards by the (per-lane different)
// index would make llvmpipe gather it lane by lane. A large scene's material
// is one gather from its address after the traversal (closest_sphere_bvh),
// cheaper than a masked one at every closer hit.
bool closest_hit(vec3 o, vec3 d, out Hit h) {
  h.t = kInfinity;
  vec4 best_cr = vec4(0.0);
  uint best_material = 0u;
  uint best_object = 0u;
  bool plane = false;
  if (kLargeScene) {
    if (kSphereCount > 0u) closest_bvh(kPrimSphere, o, d, h.t, best_cr, best_object);
    // The winner's material once, not at every hit on the way.
    if (best_object != 0u) best_material = sphere_material(best_object - 1u);
  } else {
    // The block's loops (spheres, triangles, planes, here and in
    // light_visible) are unrolled by request: NIR leaves a long one a loop,
    // whose loads llvmpipe then gathers lane by lane; unrolled, each test
    // reads constant offsets (the block past 12 spheres about 2x, the Cornell
    // box's 32 triangles 2.46x: docs/performance.md "Scenes of any size").
    [[unroll]] for (uint i = 0u; i < kSphereCount; ++i) {
      vec4 cr = scene.spheres[i].center_radius;
      uint material = scene.spheres[i].material;
      float t = intersect_sphere(o, d, cr.xyz, cr.w, 0.0, h.t);
      if (t < h.t) {
        h.t = t;
        best_cr = cr;
        best_material = material;
        best_object = i + 1u;
      }
    }
  }
  // A mesh's triangles: few in the block, unrolled; else through their BVH (in either layout, shared.h).
  if (has(kFeatureMesh) && kBlockTriangles > 0u) {
    TriRay tr = tri_ray(d);
    [[unroll]] for (uint i = 0u; i < kBlockTriangles; ++i) {
      vec2 b;
      float t = intersect_triangle(o, tr, scene.triangles[i].p0.xyz, scene.triangles[i].p1.xyz,
                                   scene.triangles[i].p2.xyz, h.t, b);
      if (t < h.t) {
        h.t = t;
        best_cr = vec4(b, 0.0, 0.0);
        best_object = kObjectTriangle | i;
      }
    }
  } else if (has(kFeatureMesh)) {
    closest_bvh(kPrimTriangle, o, d, h.t, best_cr, best_object);
  }
  [[unroll]] for (uint i = 0u; i < kPlaneCount; ++i) {
    vec4 nd = scene.planes[i].normal_offset;
    uint material = scene.planes[i].material;
    float t = intersect_plane(o, d, nd.xyz, nd.w, 0.0, h.t);
    if (t < h.t) {
      h.t = t;
      best_cr = nd;
      best_material = material;
      best_object = kObjectPlane | i;
      plane = true;
    }
  }
  if (h.t == kInfinity) return false;
  h.material = best_material;
  h.object = best_object;
  if (has(kFeatureMesh) && !plane && best_object >= kObjectTriangle) {
    triangle_surface(best_object & ~kObjectTriangle, best_cr.xy, h);
    return true;
  }
  vec3 p = o + h.t * d;
  // Re-project the hit point onto the surface: its error is then that of the
  // surface's own coordinates, not of the ray's length.
  vec3 n_sphere = normalize(p - best_cr.xyz);
  vec3 p_plane = p - best_cr.xyz * (dot(best_cr.xyz, p) - best_cr.w);
  float max_p = max(max(abs(p.x), abs(p.y)), abs(p.z));
  h.n = plane ? best_cr.xyz : n_sphere;
  h.ns = h.n;
  h.p = plane ? p_plane : best_cr.xyz + n_sphere * best_cr.w;
  h.scale = plane ? max(abs(best_cr.w), max_p)
                  : max(max(abs(best_cr.x), abs(best_cr.y)), abs(best_cr.z)) + best_cr.w;
  return true;
}

// Whether the shadow ray from o reaches light li before anything else; dist:
// how far the sampled point of a mesh light is. A small scene of spheres asks
// for the closest hit (its loop over every sphere has no early exit to gain);
// a large one, or one with a mesh, stops at the first sphere, triangle or
// plane that blocks the segment to
// the light (a sphere light's own hit, at exactly t_light, is not nearer than
// itself; a mesh light's point is approached to within 1e-4 of dist, where
// nothing but the light can be), which gives the same answer.
bool light_visible(vec3 o, vec3 d, uint li, float dist) {
  Light l = light_at(li);
  if (!kLargeScene && !has(kFeatureMesh)) {
    Hit sh;
    return closest_hit(o, d, sh) && sh.material == l.material;
  }
  float t_light;
  if (has(kFeatureMesh) && l.kind == kLightMesh) {
    t_light = dist * (1.0 - 1e-4);
  } else {
    t_light = intersect_sphere(o, d, l.center_radius.xyz, l.center_radius.w, 0.0, kInfinity);
    if (t_light == kInfinity) return false;
  }
  [[unroll]] for (uint i = 0u; i < kPlaneCount; ++i) {
    vec4 nd = scene.planes[i].normal_offset;
    if (intersect_plane(o, d, nd.xyz, nd.w, 0.0, t_light) != kInfinity) return false;
  }
  if (kLargeScene) {
    if (kSphereCount > 0u && blocks_bvh(kPrimSphere, o, d, t_light)) return false;
  } else {
    [[unroll]] for (uint i = 0u; i < kSphereCount; ++i) {
      vec4 cr = scene.spheres[i].center_radius;
      if (intersect_sphere(o, d, cr.xyz, cr.w, 0.0, t_light) != kInfinity) return false;
    }
  }
  if (has(kFeatureMesh) && kBlockTriangles > 0u) {
    TriRay tr = tri_ray(d);
    [[unroll]] for (uint i = 0u; i < kBlockTriangles; ++i) {
      vec2 b;
      if (intersect_triangle(o, tr, scene.triangles[i].p0.xyz, scene.triangles[i].p1.xyz, scene.triangles[i].p2.xyz,
                             t_light, b) != kInfinity)
        return false;
    }
    return true;
  }
  return !(has(kFeatureMesh) && blocks_bvh(kPrimTriangle, o, d, t_light));
}

// Start the next segment a few ulps off the surface, on the side it leaves to,
// so it cannot hit the surface it starts on. Relative to the coordinate scale,
// so it works at every scene scale.
vec3 spawn_origin(Hit h, vec3 n_facing, vec3 dir) {
  float eps = 2e-6 * max(h.scale, 1e-30);
  return h.p + (dot(dir, n_facing) > 0.0 ? eps : -eps) * n_facing;
}

// Beer's law, alpha^d per channel. Written so alpha = 0 and d = 0 are defined
// (pow(0, 0) and log2(0) are undefined in GLSL).
vec3 transmittance(vec3 alpha, float d) {
  vec3 tr = exp2(d * log2(max(alpha, vec3(1e-30))));
  return (d > 0.0) ? mix(tr, vec3(0.0), lessThanEqual(alpha, vec3(0.0))) : vec3(1.0);
}

vec3 diffuse_albedo(Material m, vec3 p) {
  if (!has(kFeatureChecker) || (m.flags & kMatChecker) == 0u) return m.diffuse_albedo.rgb;
  ivec3 cell = ivec3(floor(p / m.checker_albedo.a));
  return ((cell.x + cell.y + cell.z) & 1) == 0 ? m.diffuse_albedo.rgb : m.checker_albedo.rgb;
}

vec3 sky_radiance(vec3 d) {
  if (has(kFeatureSkyGradient) && u.sky_kind == kSkyGradient) return mix(u.sky_a.rgb, u.sky_b.rgb, max(d.y, 0.0));
  return u.sky_a.rgb;
}

// Next-event estimation: a direction towards one light, the light chosen by
// power. A sphere: uniform in the cone it subtends from p (pdf 1 / solid
// angle). A mesh light: a triangle chosen by area, a point uniform on it (pdf
// 1 / area, d^2 / cos in solid angle); only its front face emits.
struct LightSample {
  vec3 dir;
  float pdf;      // solid-angle density, the light choice included
  float dist;     // a mesh light: the distance to the point
  uint light;
  bool valid;
};

// 1 - cos(theta_max) for a sphere of radius^2 r2 at distance^2 d2, without the
// cancellation of 1 - sqrt(1 - x) for small lights: x / (1 + sqrt(1 - x)).
float one_minus_cos_max(float r2, float d2) {
  float x = r2 / d2;
  return x / (1.0 + sqrt(max(0.0, 1.0 - x)));
}

// A point on mesh light l, uniform in area: the triangle by a binary search of
// the cumulative areas, then the square-root warp (pbrt's uniform triangle).
LightSample sample_mesh_light(vec3 p, Light l, inout uint rng) {
  LightSample ls;
  float u1 = rng_next(rng);
  uint lo = l.first, hi = l.first + l.count - 1u;
  while (lo < hi) {
    uint mid = (lo + hi) / 2u;
    if (emitter_at(mid).p0_cdf.w < u1) lo = mid + 1u;
    else hi = mid;
  }
  Emitter e = emitter_at(lo);
  float su = sqrt(rng_next(rng)), v = rng_next(rng);
  vec3 q = e.p0_cdf.xyz + (su * (1.0 - v)) * e.e1.xyz + (su * v) * e.e2.xyz;
  vec3 to = q - p;
  float d2 = dot(to, to);
  ls.dist = sqrt(d2);
  ls.dir = to / ls.dist;
  vec3 ng = cross(e.e1.xyz, e.e2.xyz);
  float cos_l = -dot(ls.dir, ng) * inversesqrt(dot(ng, ng));
  ls.pdf = l.radiance_prob.a * d2 / (max(cos_l, 1e-30) * l.center_radius.w);
  ls.valid = cos_l > 0.0 && d2 > 0.0;
  return ls;
}

// The light that u in [0, 1) chooses by power: the first whose CDF (shared.h
// Light) exceeds u, the last where rounding left the sum short of 1; a light
// of probability 0 is never chosen. Up to the block's 16 lights a count over
// them all, unrolled (constant offsets); more (up to 256 in a large scene) a
// binary search: eight loads where a loop over every light gathered each one
// lane by lane (a scene of 256 lights 1.88x: docs/performance.md "Many lights").
uint choose_light(float u) {
  if (kLightCount <= kMaxLights) {
    uint n = 0u;
    [[unroll]] for (uint i = 0u; i + 1u < kLightCount; ++i) n += u >= light_at(i).cdf ? 1u : 0u;
    return n;
  }
  uint lo = 0u, hi = kLightCount - 1u;  // the answer is in [lo, hi]
  while (lo < hi) {
    uint mid = (lo + hi) / 2u;
    if (u < light_at(mid).cdf) hi = mid;
    else lo = mid + 1u;
  }
  return lo;
}

LightSample sample_light(vec3 p, inout uint rng) {
  LightSample ls;
  ls.light = choose_light(rng_next(rng));
  Light l = light_at(ls.light);
  if (has(kFeatureMesh) && l.kind == kLightMesh) {
    uint chosen = ls.light;
    ls = sample_mesh_light(p, l, rng);
    ls.light = chosen;
    return ls;
  }
  vec4 cr = l.center_radius;
  vec3 to = cr.xyz - p;
  float d2 = dot(to, to), r2 = cr.w * cr.w;
  float omc = one_minus_cos_max(r2, d2);
  float cos_t = 1.0 - rng_next(rng) * omc;
  float sin_t = sqrt(max(0.0, 1.0 - cos_t * cos_t));
  float phi = 2.0 * kPi * rng_next(rng);
  vec3 w = to * inversesqrt(d2);
  vec3 a = abs(w.x) > 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
  vec3 t = normalize(cross(a, w)), b = cross(w, t);
  ls.dir = normalize(sin_t * cos(phi) * t + sin_t * sin(phi) * b + cos_t * w);
  ls.pdf = l.radiance_prob.a / (2.0 * kPi * omc);
  ls.dist = 0.0;
  ls.valid = d2 > r2;  // not inside the light
  return ls;
}

// The density sample_light would have given the direction d from p towards
// light i, whose surface the ray hit at h (a mesh light: on its front face).
float light_pdf(vec3 p, uint i, vec3 d, Hit h) {
  Light l = light_at(i);
  if (has(kFeatureMesh) && l.kind == kLightMesh)
    return l.radiance_prob.a * h.t * h.t / (max(-dot(d, h.n), 1e-30) * l.center_radius.w);
  vec3 to = l.center_radius.xyz - p;
  return l.radiance_prob.a / (2.0 * kPi * one_minus_cos_max(l.center_radius.w * l.center_radius.w, dot(to, to)));
}

// Power heuristic (beta = 2) weight of the strategy with density a.
float power_heuristic(float a, float b) { return (a * a) / max(a * a + b * b, 1e-30); }

// first, first_valid: the camera ray's hit (for the distance image and the chain).
vec3 trace_path(vec3 o, vec3 d, inout uint rng, out Hit first, out bool first_valid) {
  const bool nee = has(kFeatureLightSampling) && kLightCount > 0u;
  vec3 radiance = vec3(0.0);
  vec3 throughput = vec3(1.0);
  first_valid = false;
  // The previous vertex, for the MIS weight of an emitter the BSDF sample hits.
  bool prev_diffuse = false;
  float prev_pdf = 0.0;
  vec3 prev_p = vec3(0.0);
  for (uint depth = 0u; depth < kMaxDepth; ++depth) {
    Hit h;
    count_ray(kRayCountPath);
    if (!closest_hit(o, d, h)) {
      radiance += throughput * sky_radiance(d);
      break;
    }
    if (depth == 0u) {
      first = h;
      first_valid = true;
    }
    Material m = material_at(h.material);
    bool entering = dot(d, h.n) < 0.0;
    vec3 n = entering ? h.n : -h.n;     // geometric, facing the ray: the side decisions and the spawn offset
    vec3 ns = entering ? h.ns : -h.ns;  // shading, on n's side: the lobes
    // A segment that ends on a back face travelled inside that object.
    if (has(kFeatureAbsorption) && !entering) throughput *= transmittance(m.absorption.rgb, h.t);
    if (has(kFeatureEmitter) && (m.flags & kMatEmissive) != 0u) {
      // A triangle emits from its front face only (as the light sampling assumes).
      if (has(kFeatureMesh) && h.object >= kObjectTriangle && !entering) break;
      // After a diffuse vertex light sampling could have found this light too:
      // weight by MIS. After the camera or a specular vertex: in full.
      float w = 1.0;
      if (nee && prev_diffuse) w = power_heuristic(prev_pdf, light_pdf(prev_p, m.light, d, h));
      radiance += throughput * m.emission.rgb * w;
      break;
    }
    float lobe = rng_next(rng);
    vec3 next;
    prev_diffuse = false;
    if (has(kFeatureDiffuse) && lobe < m.diffuse_albedo.a) {
      // Seen from below its shading normal a smooth mesh's diffuse lobe reflects nothing (as Mitsuba's).
      if (has(kFeatureMesh) && dot(ns, d) >= 0.0) break;
      vec3 albedo = diffuse_albedo(m, h.p);
      // Light sampling, if a shadow segment still fits in max_depth.
      if (nee && depth + 1u < kMaxDepth) {
        LightSample ls = sample_light(h.p, rng);
        float cos_l = dot(ns, ls.dir);
        if (ls.valid && cos_l > 0.0) {
          count_ray(kRayCountShadow);
          // Anything in between, glass included, blocks it (no caustics by light sampling).
          if (light_visible(spawn_origin(h, n, ls.dir), ls.dir, ls.light, ls.dist)) {
            float w = power_heuristic(ls.pdf, cos_l / kPi);
            radiance += throughput * (albedo / kPi) * light_at(ls.light).radiance_prob.rgb * cos_l * w / ls.pdf;
          }
        }
      }
      scatter_diffuse(ns, albedo, rng, next, throughput);
      prev_diffuse = true;
      prev_pdf = max(dot(ns, next), 0.0) / kPi;
      prev_p = h.p;
    } else if (has(kFeatureMetal) && lobe < m.diffuse_albedo.a + m.metal_albedo.a) {
      float fuzz = has(kFeatureFuzz) ? m.fuzz : 0.0;
      if (!scatter_metal(d, ns, m.metal_albedo.rgb, fuzz, rng, next, throughput)) break;
    } else if (has(kFeatureDielectric)) {
      scatter_dielectric(d, ns, entering, m.ior, rng, next, throughput);
    } else {
      break;  // unreachable: every material has a lobe the mask contains
    }
    o = spawn_origin(h, n, next);
    d = next;
  }
  return radiance;
}

