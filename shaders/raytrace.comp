#version 460
// raytrace.comp: one path per sample. Spheres and planes, materials mixing a
// diffuse, a metal and a dielectric lobe, absorption inside objects, spherical
// lights that end the path. Writes the mean colour of the pixel's samples and
// the distance to the first hit of sample 0's camera ray (+inf for the sky).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "shared.h"
#include "random.glsl"
#include "intersect.glsl"
#include "scatter.glsl"

layout(local_size_x = kTileX, local_size_y = kTileY) in;
layout(constant_id = kSpecGeometryOnly) const uint kGeometryOnly = 0;

layout(std430, binding = kRtBindingColour) buffer RawBlock { vec4 raw[]; };  // read from the second pass on
layout(push_constant) uniform PassBlock { RaytracePass pass; };
layout(binding = kRtBindingTarget, rgba32f) uniform writeonly image2D out_target;  // with kFeatureChain
layout(binding = kRtBindingChain, r32ui) uniform writeonly uimage2D out_chain;     // with kFeatureChain
layout(std430, binding = kRtBindingGuide) writeonly buffer GuideBlock { uvec4 guide[]; };  // with kFeatureGuide

#include "trace.glsl"
#include "guide.glsl"
#include "trace_pattern.glsl"

// What the denoise stage divides the colour by: the material's reflectance at
// p, its lobes weighted by their probabilities (a dielectric's as white); 1
// for a light, whose colour is its own.
vec3 surface_albedo(Material m, vec3 p) {
  if ((m.flags & kMatEmissive) != 0u) return vec3(1.0);
  return m.diffuse_albedo.a * diffuse_albedo(m, p) + m.metal_albedo.a * m.metal_albedo.rgb +
         vec3(m.absorption.a);
}

// The guide of what a ray shows after len along the way (the sky where it hit
// nothing), tinted by the mirrors on the way.
Guide guide_of(Hit h, bool hit, vec3 d, vec3 tint, float len) {
  if (!hit) return Guide(tint, -d, kInfinity);
  return Guide(tint * surface_albedo(material_at(h.material), h.p), dot(d, h.n) < 0.0 ? h.ns : -h.ns, len);
}

// Sample 0's specular chain (shared.h kChain*): its camera ray followed through
// perfect mirrors and clear glass, always by the same lobe, to the first vertex
// that is not specular. Only geometry: the colour comes from the random paths,
// so the estimate is the same unbiased one with or without the chain.
// h, hit: the camera ray's first hit, which sample 0's path already found.
// g: the denoise stage's guide of Q (with kFeatureGuide).
void trace_chain(vec3 d, Hit h, bool hit, out vec4 target, out uint chain, inout Guide g) {
  chain = 0u;
  float len = 0.0;
  vec3 tint = vec3(1.0);
  vec3 o = u.cam_origin.xyz;
  for (uint v = 0u; v <= kChainVertices; ++v) {
    if (v > 0u) {
      count_ray(kRayCountChain);
      hit = closest_hit(o, d, h);
    }
    if (!hit) {
      target = vec4(d, kInfinity);  // the sky: a point at infinity, only its direction
      if (has(kFeatureGuide)) g = guide_of(h, false, d, tint, kInfinity);
      return;
    }
    len += h.t;
    Material m = material_at(h.material);
    uint kind = specular_kind(m);
    // The vertex's code in the chain (shared.h kChain*): none for a sphere
    // past kChainObjectMask's codes, or for a triangle after the first vertex
    // (a mesh chain has one vertex); those chains are kChainTooLong.
    bool mesh = has(kFeatureMesh) && h.object >= kObjectTriangle;
    bool plane = h.object >= kObjectPlane && !mesh;
    uint code = plane ? kChainPlane + (h.object & ~kObjectPlane) : h.object;
    bool coded = mesh ? v == 0u : (plane || code < kChainPlane);
    bool full = v == kChainVertices || (chain & kChainMesh) != 0u;
    if (kind == 0u || full || !coded) {
      if (kind != 0u) chain |= kChainTooLong;
      target = vec4(h.p - u.cam_origin.xyz, len);
      if (has(kFeatureGuide)) g = guide_of(h, true, d, tint, len);
      return;
    }
    if (kind == 1u) tint *= m.metal_albedo.rgb;
    bool entering = dot(d, h.n) < 0.0;
    vec3 n = entering ? h.n : -h.n;
    vec3 ns = entering ? h.ns : -h.ns;
    vec3 next;
    float F = 1.0;
    bool refracted = kind == 2u && chain_refract(d, ns, entering, m.ior, next, F) && F <= 0.5;
    if (!refracted) next = reflect(d, ns);
    if (mesh)
      chain = kChainMesh | (h.object & kChainMeshIndex) | (refracted ? 0u : kChainMeshReflect);
    else
      chain |= (code | (refracted ? 0u : kChainReflect)) << (kChainBits * v);
    o = spawn_origin(h, n, next);
    d = next;
  }
  target = vec4(d, kInfinity);  // not reached
}

// What sample 0's first hit leaves besides the colour, traced pixel or not:
// the denoise stage's guide, and the specular chain's images where there is a
// chain. Returns the distance as the raw colour keeps it (negated with a chain).
float store_first_hit(uvec2 pix, uint pixel_index, Hit first, bool valid, vec3 dir, float distance) {
  Guide g = Guide(vec3(1.0), vec3(0.0, 0.0, 1.0), kInfinity);
  if (has(kFeatureGuide)) g = guide_of(first, valid, dir, vec3(1.0), distance);
  if (has(kFeatureChain)) {
    vec4 target;
    uint chain;
    trace_chain(dir, first, valid, target, chain, g);
    if (chain != 0u) {
      // Tagged (chain.glsl): the next frame's reprojection reads it as this pixel's history length.
      imageStore(out_target, ivec2(pix), vec4(target.xyz, tagged(target.w, chain)));
      imageStore(out_chain, ivec2(pix), uvec4(chain));
      distance = -distance;  // shared.h: this pixel has a chain
    }
  }
  if (has(kFeatureGuide)) guide[pixel_index] = pack_guide(g);
  return distance;
}

// The geometry pass (kGeometryOnly): sample 0's camera ray, its first hit,
// chain and guide, as a traced pixel has them, and no colour (the raw colour
// is 0: accumulate knows from the trace pattern which pixels have one).
void geometry_only(uvec2 pix, uint pixel_index) {
  vec2 uv = (vec2(pix) + u.jitter.xy) / vec2(u.width, u.height);
  vec3 dir = normalize(u.cam_top_left.xyz + uv.x * u.cam_horizontal.xyz + uv.y * u.cam_vertical.xyz);
  Hit first;
  count_ray(kRayCountPath);
  bool valid = closest_hit(u.cam_origin.xyz, dir, first);
  raw[pixel_index] = vec4(0.0, 0.0, 0.0, store_first_hit(pix, pixel_index, first, valid, dir, valid ? first.t : kInfinity));
  if (has(kFeatureCountRays))
    for (uint k = 0u; k < kRayCounts; ++k) atomicAdd(ray_count[k], rays[k]);
}

void main() {
  // The workgroup's tile row, in the order of RaytracePass.row_stride (a permutation of the rows).
  uint tile_row = (gl_WorkGroupID.y * pass.row_stride) % gl_NumWorkGroups.y;
  // With a trace fraction below 1 the grid covers the frame's traced pixels
  // only, and the geometry pass's grid (one layer a pixel of the pattern) the others.
  uvec2 cell = uvec2(gl_GlobalInvocationID.x, tile_row * kTileY + gl_LocalInvocationID.y);
  if (kGeometryOnly != 0u) {
    // Every untraced pixel of the cell (3 of a 2x2 block, or 1): lavapipe
    // pays about 11 ns an invocation, which one pixel each made a third of the pass.
    for (uint k = 0u; k + 1u < trace_divisor(); ++k) {
      uvec2 q = untraced_pixel(cell, k);
      if (q.x < u.width && q.y < u.height) geometry_only(q, q.y * u.width + q.x);
    }
    return;
  }
  uvec2 pix = traced_pixel(cell);
  if (pix.x >= u.width || pix.y >= u.height) return;
  vec2 size = vec2(u.width, u.height);
  uint pixel_index = pix.y * u.width + pix.x;
  // Compensated (Kahan) summation: a plain float sum of thousands of samples
  // drifts (32768 samples of a constant 0.1 came out 3 % low).
  vec3 sum = vec3(0.0), carry = vec3(0.0);
  float distance = kInfinity;
  Hit first;
  bool first_valid = false;
  vec3 first_dir = vec3(0.0);
  for (uint k = 0u; k < kSpp; ++k) {
    uint s = pass.first_sample + k;
    uint rng = rng_init(u.seed, u.frame, pixel_index, s);
    // Box filter: a uniform position inside the pixel. Sample 0 takes the
    // frame's shared offset (see FrameUniforms.jitter), uniform over frames.
    vec2 jitter = vec2(rng_next(rng), rng_next(rng));
    if (s == 0u) jitter = u.jitter.xy;
    vec2 uv = (vec2(pix) + jitter) / size;
    vec3 dir = normalize(u.cam_top_left.xyz + uv.x * u.cam_horizontal.xyz + uv.y * u.cam_vertical.xyz);
    Hit h0;
    bool h0_valid;
    vec3 y = trace_path(u.cam_origin.xyz, dir, rng, h0, h0_valid) - carry;
    vec3 total = sum + y;
    carry = (total - sum) - y;
    sum = total;
    if (s == 0u) {
      distance = h0_valid ? h0.t : kInfinity;
      first = h0;
      first_valid = h0_valid;
      first_dir = dir;
    }
  }
  vec3 colour = sum / float(kSpp);
  if ((u.trace_pattern & kTraceDebugHang) != 0u) {
    // Debug: about 4e9 dependent steps a pixel (minutes), the result kept so
    // that the compiler cannot drop the loop.
    uint x = pixel_index;
    for (uint i = 0u; i < 0xffffffffu; ++i) x = x * 1664525u + 1013904223u;
    colour.r += float(x == 0x9e3779b9u);
  }
  // Passes of equal size: the running mean of the passes' means. The first
  // pass's distance stays.
  if (pass.pass > 0u) {
    vec4 before = raw[pixel_index];
    colour = mix(before.rgb, colour, 1.0 / float(pass.pass + 1u));
    distance = before.a;
  }
  if (has(kFeatureInjectNonFinite)) {
    uint k = (pix.x * 7u + pix.y * 13u + u.frame) % 17u;
    if (k == 0u) colour.g = uintBitsToFloat(0x7fc00000u);  // NaN
    if (k == 1u) colour.r = uintBitsToFloat(0x7f800000u);  // +Inf
  }
  // The guide of the first hit (or with chains of what the chain ends on) and the chain, once.
  if (pass.pass == 0u) distance = store_first_hit(pix, pixel_index, first, first_valid, first_dir, distance);
  raw[pixel_index] = vec4(colour, distance);
  if (has(kFeatureCountRays))
    for (uint k = 0u; k < kRayCounts; ++k) atomicAdd(ray_count[k], rays[k]);
}
