// guide.glsl: the denoise stage's guide of a pixel (shared.h kRtBindingGuide):
// the albedo, normal and depth of what sample 0 shows, packed in one uvec4.
// Written by raytrace.comp, read by accumulate.comp (the albedo) and the
// denoise passes.

struct Guide {
  vec3 albedo;  // what the colour is divided by (1 for the sky and lights)
  vec3 normal;  // unit, facing the ray that arrived (the sky: towards the camera)
  float depth;  // the path's length to what the pixel shows, +inf for the sky
};

// Octahedral normal (Meyer et al. 2010): two snorm16 in one uint, about 1e-4 rad.
uint pack_normal(vec3 n) {
  n /= abs(n.x) + abs(n.y) + abs(n.z);
  vec2 e = n.xy;
  if (n.z < 0.0) e = (1.0 - abs(n.yx)) * vec2(n.x >= 0.0 ? 1.0 : -1.0, n.y >= 0.0 ? 1.0 : -1.0);
  return packSnorm2x16(e);
}
vec3 unpack_normal(uint bits) {
  vec2 e = unpackSnorm2x16(bits);
  vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
  if (n.z < 0.0) n.xy = (1.0 - abs(n.yx)) * vec2(n.x >= 0.0 ? 1.0 : -1.0, n.y >= 0.0 ? 1.0 : -1.0);
  return normalize(n);
}

uvec4 pack_guide(Guide g) {
  return uvec4(packHalf2x16(g.albedo.rg), packHalf2x16(vec2(g.albedo.b, 0.0)), pack_normal(g.normal),
               floatBitsToUint(g.depth));
}
vec3 guide_albedo(uvec4 p) { return vec3(unpackHalf2x16(p.x), unpackHalf2x16(p.y).x); }
