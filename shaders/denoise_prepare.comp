#version 460
// denoise_prepare.comp: the first pass of the denoise stage (shared.h
// kDenoise*). Per pixel: the accumulated colour divided by the accumulated
// albedo (the illumination the filter smooths), the samples' luma variance
// from the history's moments (or a mark that the history is too short for
// it), and the depth gradient, which the a-trous passes' depth test scales
// with (there is no rasteriser to give it).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "shared.h"
#include "guide.glsl"
#include "denoise.glsl"

layout(binding = kDnBindingHistory, rgba32f) uniform readonly image2D history;  // rgb colour, a frames
layout(binding = kDnBindingFeatures, rgba32f) uniform readonly image2D features;

// Frames of history below which the moments do not give the variance (a
// spatial estimate then, in the variance pass): SVGF's 4.
const float kMinTemporalFrames = 4.0;

float depth_at(ivec2 p) {
  p = clamp(p, ivec2(0), ivec2(u.width, u.height) - 1);
  return uintBitsToFloat(guide_buffer().v[pixel_index(p)].w);
}

// The depth's change per pixel along one axis: the smaller of the two one-sided
// differences, so that a neighbour across an edge does not count; 0 where
// a side is the sky.
float gradient(float z, float before, float after) {
  float a = z - before, b = after - z;
  float g = abs(a) < abs(b) ? a : b;
  return is_sky(z) || is_sky(before) || is_sky(after) || !(abs(g) < 65000.0) ? 0.0 : g;
}

void denoise_pixel(ivec2 pix) {
  uint i = pixel_index(pix);
  vec4 hist = imageLoad(history, pix);
  vec3 c = hist.rgb;
  float n = hist.a;
  vec4 f = imageLoad(features, pix);
  // Rounded to half, as aux keeps it, so that the last pass's multiply undoes
  // this division exactly. A channel of (nearly) no reflectance is not divided.
  vec3 albedo = mix(f.rgb, vec3(1.0), lessThan(f.rgb, vec3(1e-3)));
  albedo = vec3(unpackHalf2x16(packHalf2x16(albedo.rg)), unpackHalf2x16(packHalf2x16(vec2(albedo.b, 0.0))).x);
  vec3 illum = c / albedo;
  // The samples' variance of the colour's luma, carried to the illumination's.
  float y = luma(c), ya = luma(albedo);
  float var = n >= kMinTemporalFrames ? max(0.0, f.a - y * y) / (ya * ya) : -1.0;
  uvec4 g = guide_buffer().v[i];
  float z = uintBitsToFloat(g.w);
  vec2 grad = vec2(gradient(z, depth_at(pix - ivec2(1, 0)), depth_at(pix + ivec2(1, 0))),
                   gradient(z, depth_at(pix - ivec2(0, 1)), depth_at(pix + ivec2(0, 1))));
  dst_buffer().v[i] = vec4(illum, var);
  // The sky's depth as a huge finite number: the a-trous depth test then
  // passes the sky with the sky alone, with no test of its own.
  geometry_buffer().v[i] = vec4(unpack_normal(g.z), is_sky(z) ? 1e30 : z);
  aux_buffer().v[i] = uvec4(packHalf2x16(grad), packHalf2x16(albedo.rg), packHalf2x16(vec2(albedo.b, min(n, 65504.0))),
                            0u);
}
