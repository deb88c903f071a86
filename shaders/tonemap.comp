#version 460
// tonemap.comp: linear radiance to display sRGB (srgb.glsl).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "shared.h"
#include "srgb.glsl"

layout(local_size_x = kTileX, local_size_y = kTileY) in;

layout(std140, binding = kTmBindingFrame) uniform FrameBlock { FrameUniforms u; };
layout(binding = kTmBindingInput, rgba32f) uniform readonly image2D in_colour;
layout(binding = kTmBindingOutput, rgba8) uniform writeonly image2D out_ldr;
layout(std430, binding = kTmBindingRaw) readonly buffer RawBlock { vec4 raw[]; };
layout(constant_id = kSpecTmFromRaw) const uint kFromRaw = 0;

void tonemap_pixel(ivec2 pix) {
  vec3 c = kFromRaw != 0u ? raw[pix.y * u.width + pix.x].rgb : imageLoad(in_colour, pix).rgb;
  imageStore(out_ldr, pix, display_colour(c, u.exposure));
}

void main() {
  uint y = gl_GlobalInvocationID.y;
  uint x0 = gl_GlobalInvocationID.x * kTonemapPixelsPerInvocation;
  if (y >= u.height) return;
  [[unroll]] for (uint k = 0u; k < kTonemapPixelsPerInvocation; ++k)
    tonemap_pixel(ivec2(min(x0 + k, u.width - 1u), y));
}
