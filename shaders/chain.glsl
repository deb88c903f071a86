// chain.glsl: the deterministic specular chain of a pixel (shared.h kChain*),
// traced by the raytrace stage from the camera and replayed by the accumulate
// stage from the previous camera. Needs intersect.glsl, scatter.glsl
// (fresnel_dielectric), scene_access.glsl and a uniform
// block named `scene` (SceneUniforms).

// The path length to what a pixel shows, as the next frame's reprojection
// reads it, carries a tag of the pixel's chain in its lowest 8 mantissa bits (a
// relative change below 3e-5, far under the rejection threshold), so every
// bilinear tap is checked against the chain without another image read: a
// mirror tap whose path length happens to match a ground pixel's distance is
// not mixed in. 0 for no chain; the full chain is compared at the strongest
// tap. The raytrace stage tags the target's length (chain pixels), the
// accumulate stage a first-hit distance as it reads it (no chain).
uint chain_tag(uint chain) { return chain == 0u ? 0u : (((chain * 2654435761u) >> 25) | 0x80u); }
float tagged(float len, uint chain) {
  return floatBitsToUint(len) == 0x7f800000u ? len  // the sky (+inf) stays
                                             : uintBitsToFloat((floatBitsToUint(len) & ~0xffu) | chain_tag(chain));
}
uint tag_of(float len) { return floatBitsToUint(len) & 0xffu; }

// 1: a perfect mirror (a metal lobe alone, no fuzz); 2: a smooth dielectric (a
// dielectric lobe alone); 0: anything else (diffuse, glossy, mixtures, lights),
// where the chain ends. Lobe probabilities are weights divided by their sum,
// so a single lobe is exactly 1.
uint specular_kind(Material m) {
  if ((m.flags & kMatEmissive) != 0u) return 0u;
  if (m.metal_albedo.a >= 1.0 && m.fuzz == 0.0) return 1u;
  if (m.absorption.a >= 1.0) return 2u;
  return 0u;
}

// The refracted direction through a smooth interface (n faces the incoming
// ray d); false under total internal reflection. F is Fresnel's reflectance.
bool chain_refract(vec3 d, vec3 n, bool entering, float ior, out vec3 dir, out float F) {
  float eta_i = entering ? 1.0 : ior;
  float eta_t = entering ? ior : 1.0;
  float cos_i = min(1.0, -dot(d, n));
  float cos_t;
  F = fresnel_dielectric(cos_i, eta_i, eta_t, cos_t);
  float ratio = eta_i / eta_t;
  dir = normalize(ratio * d + (ratio * cos_i - cos_t) * n);
  return F < 1.0;
}

// A mesh chain's one vertex (shared.h kChainMesh): the recorded triangle's
// plane, extended past its edges (the solver's steps may leave it), with the
// shading normal interpolated there (extrapolated outside), so a smooth
// curved mirror reflects as it was traced.
bool follow_mesh_vertex(uint chain, inout vec3 o, inout vec3 d, inout float len) {
  uint k = chain & kChainMeshIndex;
  Triangle tri = triangle_at(k);
  vec3 e1 = tri.p1.xyz - tri.p0.xyz, e2 = tri.p2.xyz - tri.p0.xyz;
  vec3 N = cross(e1, e2);
  vec3 n = normalize(N);
  float t = intersect_plane(o, d, n, dot(n, tri.p0.xyz), 0.0, kInfinity);
  if (t == kInfinity) return false;
  vec3 p = o + t * d;
  // p's weights of p1 and p2 in the triangle's plane.
  vec2 b = vec2(dot(N, cross(p - tri.p0.xyz, e2)), dot(N, cross(e1, p - tri.p0.xyz))) / dot(N, N);
  vec3 ns = triangle_shading_normal(k, tri, b, n);
  len += t;
  bool entering = dot(d, n) < 0.0;
  vec3 nf = entering ? n : -n, nsf = entering ? ns : -ns;
  vec3 next;
  if ((chain & kChainMeshReflect) != 0u) {
    next = reflect(d, nsf);
  } else {
    float F;
    if (!chain_refract(d, nsf, entering, material_at(floatBitsToUint(tri.p0.w)).ior, next, F)) return false;
  }
  float eps = 2e-6 * max(triangle_scale(tri), 1e-30);
  o = p + (dot(next, nf) > 0.0 ? eps : -eps) * nf;
  d = next;
  return true;
}

uint chain_code(uint chain, uint vertex) { return (chain >> (kChainBits * vertex)) & ((1u << kChainBits) - 1u); }

// Replays the chain from origin o along unit direction d: each recorded object
// is intersected in turn (the nearest hit ahead: from inside a sphere its far
// side) and left the way it was left when the chain was recorded. On return o
// and d are the last segment's start and direction and len the length so far.
// False when an object is missed or a refraction has become impossible.
bool follow_chain(uint chain, inout vec3 o, inout vec3 d, out float len) {
  len = 0.0;
  if ((chain & kChainMesh) != 0u) return follow_mesh_vertex(chain, o, d, len);
  for (uint v = 0u; v < kChainVertices; ++v) {
    uint code = chain_code(chain, v);
    uint obj = code & kChainObjectMask;
    if (obj == 0u) break;
    float t;
    vec3 n, p;
    uint material;
    float scale;
    if (obj >= kChainPlane) {
      vec4 nd = scene.planes[obj - kChainPlane].normal_offset;
      material = scene.planes[obj - kChainPlane].material;
      t = intersect_plane(o, d, nd.xyz, nd.w, 0.0, kInfinity);
      n = nd.xyz;
      p = o + t * d;
      scale = max(abs(nd.w), max(max(abs(p.x), abs(p.y)), abs(p.z)));
    } else {
      vec4 cr = sphere_geometry(obj - 1u);
      material = sphere_material(obj - 1u);
      t = intersect_sphere(o, d, cr.xyz, cr.w, 0.0, kInfinity);
      n = normalize(o + t * d - cr.xyz);
      p = cr.xyz + n * cr.w;
      scale = max(max(abs(cr.x), abs(cr.y)), abs(cr.z)) + cr.w;
    }
    if (t == kInfinity) return false;
    len += t;
    bool entering = dot(d, n) < 0.0;
    vec3 nf = entering ? n : -n;
    vec3 next;
    if ((code & kChainReflect) != 0u) {
      next = reflect(d, nf);
    } else {
      float F;
      if (!chain_refract(d, nf, entering, material_at(material).ior, next, F)) return false;
    }
    // The spawn offset of raytrace.comp's spawn_origin.
    float eps = 2e-6 * max(scale, 1e-30);
    o = p + (dot(next, nf) > 0.0 ? eps : -eps) * nf;
    d = next;
  }
  return true;
}
