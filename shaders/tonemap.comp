#version 460
// tonemap.comp: linear radiance to display sRGB. Exposure scales by 2^stops,
// then the exact sRGB transfer function (IEC 61966-2-1) with a hard clip; the
// 8-bit quantisation happens in the rgba8 image store.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "shared.h"

layout(local_size_x = kTileX, local_size_y = kTileY) in;

layout(std140, binding = kTmBindingFrame) uniform FrameBlock { FrameUniforms u; };
layout(binding = kTmBindingInput, rgba32f) uniform readonly image2D in_colour;
layout(binding = kTmBindingOutput, rgba8) uniform writeonly image2D out_ldr;
layout(std430, binding = kTmBindingRaw) readonly buffer RawBlock { vec4 raw[]; };
layout(constant_id = kSpecTmFromRaw) const uint kFromRaw = 0;

vec3 srgb_encode(vec3 linear) {
  vec3 c = clamp(linear, 0.0, 1.0);
  return mix(1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, 12.92 * c, lessThanEqual(c, vec3(0.0031308)));
}

void tonemap_pixel(ivec2 pix) {
  vec3 c = (kFromRaw != 0u ? raw[pix.y * u.width + pix.x].rgb : imageLoad(in_colour, pix).rgb) * u.exposure;
  // NaN fails every comparison; clamp() of NaN is undefined, so map it to black here.
  if (!(c.r >= 0.0 && c.g >= 0.0 && c.b >= 0.0)) c = max(c, vec3(0.0));
  imageStore(out_ldr, pix, vec4(srgb_encode(c), 1.0));
}

void main() {
  uint y = gl_GlobalInvocationID.y;
  uint x0 = gl_GlobalInvocationID.x * kTonemapPixelsPerInvocation;
  if (y >= u.height) return;
  [[unroll]] for (uint k = 0u; k < kTonemapPixelsPerInvocation; ++k)
    tonemap_pixel(ivec2(min(x0 + k, u.width - 1u), y));
}
