#version 460
// denoise_atrous.comp: one a-trous wavelet pass of the denoise stage (SVGF):
// a 3x3 B-spline kernel (1/4, 1/2, 1/4) whose taps lie step pixels apart
// (step 1, 2, 4, ... over the passes), each tap weighted by how much it looks
// like the centre: its depth (against the centre's depth gradient), its normal
// and its luminance (against sigma_luma standard deviations of the centre's
// mean, so that the test narrows as the history converges and a converged
// image passes through). The variance is filtered along (with the squared
// weights), for the next pass's test. The last pass multiplies the albedo back
// and writes the output; with kSpecDnFeedback the first pass's output also
// replaces the colour history (SVGF's choice, measured in docs/denoise.md).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "shared.h"
#include "guide.glsl"
#include "denoise.glsl"

layout(constant_id = kSpecDnLast) const uint kLast = 0;
layout(constant_id = kSpecDnFeedback) const uint kFeedback = 0;
layout(binding = kDnBindingHistory, rgba32f) uniform image2D history;  // with kFeedback, in the first pass

// The normal test, max(0, n_c . n)^128 (SVGF's exponent) as seven squarings:
// llvmpipe's pow is a log and an exp.
float normal_weight(float c) {
  c = max(c, 0.0);
  c *= c; c *= c; c *= c; c *= c; c *= c; c *= c; c *= c;
  return c;
}

void denoise_pixel(ivec2 pix) {
  uint i = pixel_index(pix);
  ivec2 size = ivec2(u.width, u.height);
  int step = int(pc.step);
  vec4 centre = src_buffer().v[i];
  vec4 geo_c = geometry_buffer().v[i];
  uvec4 aux = aux_buffer().v[i];
  vec2 grad = unpackHalf2x16(aux.x) * (pc.params.z * float(step));
  float l_c = luma(centre.rgb);
  // Where the variance is 0 only the same luminance passes (a constant
  // region, or the centre alone).
  float inv_l = 1.0 / (pc.params.x * sqrt(max(centre.a, 0.0)) + 1e-10);
  // The depth test's scale along each of the four directions of the taps
  // (x, y and the diagonals), once a pixel rather than once a tap. The sky's
  // depth is huge (prepare), so it passes only with the sky.
  float eps_z = 2e-3 * geo_c.w;
  vec4 inv_z = 1.0 / (abs(vec4(grad.x, grad.y, grad.x + grad.y, grad.x - grad.y)) + eps_z);
  // The taps' rows and columns, clamped into the image (a tap outside gets no weight).
  ivec3 cols = clamp(pix.x + ivec3(-step, 0, step), 0, size.x - 1);
  ivec3 rows = clamp(pix.y + ivec3(-step, 0, step), 0, size.y - 1) * size.x;
  bvec3 col_in = equal(cols, pix.x + ivec3(-step, 0, step));
  bvec3 row_in = equal(rows, (pix.y + ivec3(-step, 0, step)) * size.x);
  const float kernel[3] = float[3](0.25, 0.5, 0.25);
  vec3 sum = vec3(0.0);
  float sum_w = 0.0, sum_v = 0.0;
  // One loop, no arrays: llvmpipe writes a private array lane by lane.
  [[unroll]] for (int k = 0; k < 9; ++k) {
    int cx = k % 3, cy = k / 3;
    uint j = uint(rows[cy] + cols[cx]);
    vec4 t = src_buffer().v[j];
    vec4 geo = geometry_buffer().v[j];
    // Which of inv_z's directions: x, y, the diagonal (+1, +1) or (+1, -1).
    int dir = cy == 1 ? 0 : cx == 1 ? 1 : cx == cy ? 2 : 3;
    // Depth against the centre's gradient along the offset and luminance
    // against the centre's standard deviation, in one exp; then the normal.
    float e = abs(geo_c.w - geo.w) * inv_z[dir] + abs(l_c - luma(t.rgb)) * inv_l;
    float w = exp(-e) * normal_weight(dot(geo_c.xyz, geo.xyz));
    w = k == 4 ? 1.0 : w;
    w = col_in[cx] && row_in[cy] ? w * (kernel[cx] * kernel[cy]) : 0.0;
    sum += w * t.rgb;
    sum_w += w;
    sum_v += w * w * t.a;
  }
  vec3 illum = sum / sum_w;
  float var = sum_v / (sum_w * sum_w);
  vec3 albedo = vec3(unpackHalf2x16(aux.y), unpackHalf2x16(aux.z).x);
  if (kLast != 0u) {
    denoised_buffer().v[i].rgb = illum * albedo;
  } else {
    dst_buffer().v[i] = vec4(illum, var);
  }
  if (kFeedback != 0u && pc.pass == 0u) imageStore(history, pix, vec4(illum * albedo, imageLoad(history, pix).a));
}
