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
  vec3 n;        // geometric normal, outward
  float scale;   // magnitude of the coordinates that produced p, for the spawn offset
  uint material;
  uint object;   // sphere i: i + 1, plane j: kChainPlane + j (shared.h kChain*)
};

// min and max as a compare and a select, std::min and std::max of the CPU
// mirror (bvh.cpp), NaN cases included: llvmpipe lowers GLSL's min and max
// with IEEE NaN rules, three instructions each on x86 (min, an unordered
// compare, a blend), where this is one (minps, maxps).
vec4 min_sel(vec4 a, vec4 b) { return mix(a, b, lessThan(b, a)); }
vec4 max_sel(vec4 a, vec4 b) { return mix(a, b, lessThan(a, b)); }

// The entry distances of the ray into a node's four child boxes (slabs), one
// a component, kInfinity where it misses or enters past t_max.
vec4 intersect_boxes(BvhNode n, vec3 o, vec3 inv_d, float t_max) {
  vec4 tx0 = (n.lo_x - o.x) * inv_d.x, tx1 = (n.hi_x - o.x) * inv_d.x;
  vec4 ty0 = (n.lo_y - o.y) * inv_d.y, ty1 = (n.hi_y - o.y) * inv_d.y;
  vec4 tz0 = (n.lo_z - o.z) * inv_d.z, tz1 = (n.hi_z - o.z) * inv_d.z;
  vec4 enter = max_sel(max_sel(min_sel(tx0, tx1), min_sel(ty0, ty1)), max_sel(min_sel(tz0, tz1), vec4(0.0)));
  vec4 exit = min_sel(min_sel(max_sel(tx0, tx1), max_sel(ty0, ty1)), min_sel(max_sel(tz0, tz1), vec4(t_max)));
  return mix(vec4(kInfinity), enter, lessThanEqual(enter, exit));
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

// A node as the traversal carries it: its reference, first << 4 | count
// (shared.h BvhNode), and its entry distance. The nearest sphere through the
// BVH (a large scene): a node's four children are tested from it, sorted by
// entry distance, the nearest visited next and the others pushed, farthest
// first, each with its distance, and skipped when popped behind the nearest
// hit so far. One loop whose turn does a leaf (its spheres unrolled), the pop
// after it and an interior node: llvmpipe runs a loop until its last lane is
// done, and both sides of a branch whenever its lanes disagree, so nested
// loops (a leaf's spheres, the pops) would keep every lane waiting for the
// slowest at each level, and a turn of either a leaf or a node would cost
// both. A push is a branch of its own: llvmpipe writes a private array lane
// by lane, and skips a branch no lane takes, which the pushes of the third
// and fourth children nearly always are (a ray enters one or two of four
// sibling boxes; 1.16x against writing every slot). The same closest hits as
// brute force on the CPU (engine/scene/bvh.cpp, tested) and on the device
// (the two layouts give the same bytes, tested).
void closest_sphere_bvh(vec3 o, vec3 d, inout float best_t, inout vec4 best_cr, inout uint best_material,
                        inout uint best_object) {
  vec3 inv_d = 1.0 / d;
  uint stack[kBvhStackSize];
  float stack_t[kBvhStackSize];
  uint sp = 0u;
  uint ref = 0u;  // the root, an interior node
  float t_ref = 0.0;
  while (true) {
    uint first = ref >> 4u, count = ref & 15u;
    if (count > 0u && t_ref < best_t) {
      for (uint j = 0u; j < kBvhLeafSize; ++j) {
        if (j < count) {
          uint k = first + j;
          vec4 cr = sphere_geometry(k);
          float t = intersect_sphere(o, d, cr.xyz, cr.w, 0.0, best_t);
          if (t < best_t) {
            best_t = t;
            best_cr = cr;
            best_object = k + 1u;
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
      BvhNode n = bvh_node(first);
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
  // The winner's material once, not at every hit on the way.
  if (best_object != 0u) best_material = sphere_material(best_object - 1u);
}

// Whether any sphere lies along the ray before t_max: closest_sphere_bvh's
// traversal without the ordering, stopping at the first hit.
bool sphere_blocks_bvh(vec3 o, vec3 d, float t_max) {
  vec3 inv_d = 1.0 / d;
  uint stack[kBvhStackSize];
  uint sp = 0u;
  uint ref = 0u;
  bool visit = true;
  while (true) {
    uint first = ref >> 4u, count = ref & 15u;
    if (visit && count > 0u) {
      for (uint j = 0u; j < kBvhLeafSize; ++j) {
        if (j < count) {
          vec4 cr = sphere_geometry(first + j);
          if (intersect_sphere(o, d, cr.xyz, cr.w, 0.0, t_max) != kInfinity) return true;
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
      BvhNode n = bvh_node(first);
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
    closest_sphere_bvh(o, d, h.t, best_cr, best_material, best_object);
  } else {
    for (uint i = 0u; i < kSphereCount; ++i) {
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
  for (uint i = 0u; i < kPlaneCount; ++i) {
    vec4 nd = scene.planes[i].normal_offset;
    uint material = scene.planes[i].material;
    float t = intersect_plane(o, d, nd.xyz, nd.w, 0.0, h.t);
    if (t < h.t) {
      h.t = t;
      best_cr = nd;
      best_material = material;
      best_object = kChainPlane + i;
      plane = true;
    }
  }
  if (h.t == kInfinity) return false;
  h.material = best_material;
  h.object = best_object;
  vec3 p = o + h.t * d;
  // Re-project the hit point onto the surface: its error is then that of the
  // surface's own coordinates, not of the ray's length.
  vec3 n_sphere = normalize(p - best_cr.xyz);
  vec3 p_plane = p - best_cr.xyz * (dot(best_cr.xyz, p) - best_cr.w);
  float max_p = max(max(abs(p.x), abs(p.y)), abs(p.z));
  h.n = plane ? best_cr.xyz : n_sphere;
  h.p = plane ? p_plane : best_cr.xyz + n_sphere * best_cr.w;
  h.scale = plane ? max(abs(best_cr.w), max_p)
                  : max(max(abs(best_cr.x), abs(best_cr.y)), abs(best_cr.z)) + best_cr.w;
  return true;
}

// Whether the shadow ray from o reaches light li before anything else. A
// small scene asks for the closest hit (its loop over every sphere has no
// early exit to gain); a large one stops at the first sphere or plane that
// blocks the segment to the light (the light's own hit, at exactly t_light,
// is not nearer than itself), which gives the same answer.
bool light_visible(vec3 o, vec3 d, uint li) {
  Light l = light_at(li);
  if (!kLargeScene) {
    Hit sh;
    return closest_hit(o, d, sh) && sh.material == l.material;
  }
  float t_light = intersect_sphere(o, d, l.center_radius.xyz, l.center_radius.w, 0.0, kInfinity);
  if (t_light == kInfinity) return false;
  for (uint i = 0u; i < kPlaneCount; ++i) {
    vec4 nd = scene.planes[i].normal_offset;
    if (intersect_plane(o, d, nd.xyz, nd.w, 0.0, t_light) != kInfinity) return false;
  }
  return !sphere_blocks_bvh(o, d, t_light);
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

// Next-event estimation: a direction towards one light, uniform in the cone
// the sphere subtends from p (pdf 1 / solid angle), the light chosen by power.
struct LightSample {
  vec3 dir;
  float pdf;      // solid-angle density, the light choice included
  uint light;
  bool valid;
};

// 1 - cos(theta_max) for a sphere of radius^2 r2 at distance^2 d2, without the
// cancellation of 1 - sqrt(1 - x) for small lights: x / (1 + sqrt(1 - x)).
float one_minus_cos_max(float r2, float d2) {
  float x = r2 / d2;
  return x / (1.0 + sqrt(max(0.0, 1.0 - x)));
}

LightSample sample_light(vec3 p, inout uint rng) {
  LightSample ls;
  float u = rng_next(rng);
  float acc = 0.0;
  ls.light = kLightCount - 1u;
  for (uint i = 0u; i < kLightCount; ++i) {
    float prob = light_at(i).radiance_prob.a;
    if (u >= acc && u < acc + prob) ls.light = i;
    acc += prob;
  }
  vec4 cr = light_at(ls.light).center_radius;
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
  ls.pdf = light_at(ls.light).radiance_prob.a / (2.0 * kPi * omc);
  ls.valid = d2 > r2;  // not inside the light
  return ls;
}

// The density sample_light would have given direction towards light i from p.
float light_pdf(vec3 p, uint i) {
  vec4 cr = light_at(i).center_radius;
  vec3 to = cr.xyz - p;
  return light_at(i).radiance_prob.a / (2.0 * kPi * one_minus_cos_max(cr.w * cr.w, dot(to, to)));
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
    vec3 n = entering ? h.n : -h.n;
    // A segment that ends on a back face travelled inside that object.
    if (has(kFeatureAbsorption) && !entering) throughput *= transmittance(m.absorption.rgb, h.t);
    if (has(kFeatureEmitter) && (m.flags & kMatEmissive) != 0u) {
      // After a diffuse vertex light sampling could have found this light too:
      // weight by MIS. After the camera or a specular vertex: in full.
      float w = 1.0;
      if (nee && prev_diffuse) {
        uint li = 0u;
        for (uint i = 0u; i < kLightCount; ++i)
          if (light_at(i).material == h.material) li = i;
        w = power_heuristic(prev_pdf, light_pdf(prev_p, li));
      }
      radiance += throughput * m.emission.rgb * w;
      break;
    }
    float lobe = rng_next(rng);
    vec3 next;
    prev_diffuse = false;
    if (has(kFeatureDiffuse) && lobe < m.diffuse_albedo.a) {
      vec3 albedo = diffuse_albedo(m, h.p);
      // Light sampling, if a shadow segment still fits in max_depth.
      if (nee && depth + 1u < kMaxDepth) {
        LightSample ls = sample_light(h.p, rng);
        float cos_l = dot(n, ls.dir);
        if (ls.valid && cos_l > 0.0) {
          count_ray(kRayCountShadow);
          // Anything in between, glass included, blocks it (no caustics by light sampling).
          if (light_visible(spawn_origin(h, n, ls.dir), ls.dir, ls.light)) {
            float w = power_heuristic(ls.pdf, cos_l / kPi);
            radiance += throughput * (albedo / kPi) * light_at(ls.light).radiance_prob.rgb * cos_l * w / ls.pdf;
          }
        }
      }
      scatter_diffuse(n, albedo, rng, next, throughput);
      prev_diffuse = true;
      prev_pdf = max(dot(n, next), 0.0) / kPi;
      prev_p = h.p;
    } else if (has(kFeatureMetal) && lobe < m.diffuse_albedo.a + m.metal_albedo.a) {
      float fuzz = has(kFeatureFuzz) ? m.fuzz : 0.0;
      if (!scatter_metal(d, n, m.metal_albedo.rgb, fuzz, rng, next, throughput)) break;
    } else if (has(kFeatureDielectric)) {
      scatter_dielectric(d, n, entering, m.ior, rng, next, throughput);
    } else {
      break;  // unreachable: every material has a lobe the mask contains
    }
    o = spawn_origin(h, n, next);
    d = next;
  }
  return radiance;
}

