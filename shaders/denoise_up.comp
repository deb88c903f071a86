#version 460
// denoise_up.comp: at half resolution, the last pass of the denoise stage
// (shared.h DenoisePass). Each pixel takes the filtered illumination of the
// four coarse pixels around it (bilinear weights, each times the a-trous
// depth and normal tests against the pixel's own geometry, so that a pixel
// takes nothing from another surface), plus its own detail: its illumination
// less what the same weights give from the coarse grid before filtering,
// scaled by d^4 / (d^4 + (k sigma)^4) (d the detail's luma, sigma the standard
// deviation of the pixel's mean; a Wiener gain's shape, sharpened): noise is
// dropped (a flat region keeps 1/33 of its variance, tests/test_denoise.cpp),
// an edge or a texture of light that stands out of it is kept (the gain is
// 0.87 at 8 sigma), and with no
// variance (a converged image) the pixel is exactly its own. A pixel on no coarse
// pixel's surface (a thin object) keeps its own illumination. Then the albedo
// is multiplied back, and with kSpecDnTonemap the displayed image written.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "shared.h"
#include "guide.glsl"
#include "denoise.glsl"
#include "srgb.glsl"

layout(constant_id = kSpecDnTonemap) const uint kTonemap = 0;
layout(binding = kDnBindingLdr, rgba8) uniform writeonly image2D out_ldr;

Vec4Array coarse_before() { return Vec4Array(pc.half_res.xy); }
Vec4Array full_illum() { return Vec4Array(pc.half_res.zw); }

// The gain's k: detail within k sigma of the noise is mostly dropped. At 3
// (and at d^2 / (d^2 + (2 sigma)^2)) a flat region's noise came back through
// the detail (docs/denoise.md).
const float kDetailSigmas = 5.0;

void denoise_pixel(ivec2 pix) {
  uint i = pixel_index(pix);
  vec4 own = full_illum().v[i];
  vec4 geo = geometry_buffer().v[i];
  uvec4 aux = aux_buffer().v[i];
  vec2 g = unpackHalf2x16(aux.x) * pc.params.z;
  vec3 albedo = vec3(unpackHalf2x16(aux.y), unpackHalf2x16(aux.z).x);
  // Coarse pixel c covers pixels 2c and 2c + 1: its centre is at 2c + 0.5.
  ivec2 coarse = ivec2((u.width + 1u) / 2u, (u.height + 1u) / 2u);
  vec2 f = (vec2(pix) - 0.5) * 0.5;
  ivec2 c0 = ivec2(floor(f));
  vec2 t = f - vec2(c0);
  vec3 sum_f = vec3(0.0), sum_b = vec3(0.0);
  float sum_w = 0.0;
  [[unroll]] for (int k = 0; k < 4; ++k) {
    ivec2 o = ivec2(k & 1, k >> 1);
    ivec2 c = clamp(c0 + o, ivec2(0), coarse - 1);
    uint j = uint(c.y) * uint(coarse.x) + uint(c.x);
    vec4 cg = grid_geometry_buffer().v[j];
    vec2 d = 2.0 * vec2(c) + 0.5 - vec2(pix);  // from the pixel to the coarse pixel's centre, in pixels
    float e = abs(geo.w - cg.w) / (abs(dot(d, g)) + 2e-3 * geo.w);
    float w = (o.x == 1 ? t.x : 1.0 - t.x) * (o.y == 1 ? t.y : 1.0 - t.y) * exp(-e) *
              normal_weight(dot(geo.xyz, cg.xyz));
    sum_f += w * src_buffer().v[j].rgb;
    sum_b += w * coarse_before().v[j].rgb;
    sum_w += w;
  }
  vec3 illum = own.rgb;
  if (sum_w > 1e-4) {
    vec3 detail = own.rgb - sum_b / sum_w;
    float d2 = luma(detail) * luma(detail), n2 = kDetailSigmas * kDetailSigmas * max(own.a, 0.0);
    float gain = d2 + n2 > 0.0 ? d2 * d2 / (d2 * d2 + n2 * n2) : 1.0;
    illum = max(sum_f / sum_w + gain * detail, vec3(0.0));
  }
  vec3 colour = illum * albedo;
  denoised_buffer().v[i].rgb = colour;
  if (kTonemap != 0u) imageStore(out_ldr, pix, display_colour(colour, u.exposure));
}
