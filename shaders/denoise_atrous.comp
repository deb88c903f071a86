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
// At half resolution the passes filter the coarse grid of 2x2 blocks (its
// size in the push constants) and none is the last: denoise_up.comp is.
//
// An invocation filters a quad of four pixels step apart, whose taps make a
// 4x4 grid at that spacing: 16 loads for four pixels instead of 36. On
// llvmpipe each load at a per-lane address is a gather, which is most of the
// pass's cost (docs/performance.md).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#define DENOISE_OWN_MAIN
#include "shared.h"
#include "guide.glsl"
#include "denoise.glsl"
#include "srgb.glsl"

layout(constant_id = kSpecDnLast) const uint kLast = 0;
layout(constant_id = kSpecDnFeedback) const uint kFeedback = 0;
layout(constant_id = kSpecDnTonemap) const uint kTonemap = 0;
layout(binding = kDnBindingLdr, rgba8) uniform writeonly image2D out_ldr;  // with kTonemap, in the last pass
layout(binding = kDnBindingHistory, rgba32f) uniform image2D history;  // with kFeedback, in the first pass

void main() {
  ivec2 size = ivec2(pc.width, pc.height);  // the grid filtered
  int step = int(pc.step);
  // Quads: blocks of 2 step x 2 step pixels hold step x step quads each; quad
  // (qx, qy) is the block's phase (qx % step, qy % step), its pixels that
  // corner and the corner plus step in x, in y and in both.
  ivec2 qid = ivec2(gl_GlobalInvocationID.xy);
  ivec2 base = (qid / step) * (2 * step) + qid % step;
  if (base.x >= size.x || base.y >= size.y) return;

  // The four centres (component q: pixel base + step * (q & 1, q >> 1)).
  vec4 l_c, inv_l, z_c, nx, ny, nz, ok;
  vec4 gx, gy;  // the depth gradient, times sigma_depth and the step
  vec4 eps_z;
  [[unroll]] for (int q = 0; q < 4; ++q) {
    ivec2 p = base + step * ivec2(q & 1, q >> 1);
    ok[q] = all(lessThan(p, size)) ? 1.0 : 0.0;
    uint i = grid_index(min(p, size - 1));
    vec4 centre = src_buffer().v[i];
    vec4 geo = grid_geometry_buffer().v[i];
    vec2 g = unpackHalf2x16(grid_aux_buffer().v[i].x) * (pc.params.z * float(step));
    l_c[q] = luma(centre.rgb);
    // Where the variance is 0 only the same luminance passes (a constant
    // region, or the centre alone).
    inv_l[q] = 1.0 / (pc.params.x * sqrt(max(centre.a, 0.0)) + 1e-10);
    z_c[q] = geo.w;
    nx[q] = geo.x;
    ny[q] = geo.y;
    nz[q] = geo.z;
    gx[q] = g.x;
    gy[q] = g.y;
    // The sky's depth is huge (prepare), so it passes only with the sky.
    eps_z[q] = 2e-3 * geo.w;
  }
  vec4 sum_r = vec4(0.0), sum_g = vec4(0.0), sum_b = vec4(0.0), sum_w = vec4(0.0), sum_v = vec4(0.0);
  const float kernel[3] = float[3](0.25, 0.5, 0.25);
  // The 4x4 taps; each is one of the 3x3 taps of up to four of the centres.
  [[unroll]] for (int k = 0; k < 16; ++k) {
    int tx = k & 3, ty = k >> 2;
    ivec2 t_xy = base + step * ivec2(tx - 1, ty - 1);
    bool inside = all(greaterThanEqual(t_xy, ivec2(0))) && all(lessThan(t_xy, size));
    uint j = grid_index(clamp(t_xy, ivec2(0), size - 1));
    vec4 t = src_buffer().v[j];
    vec4 geo = grid_geometry_buffer().v[j];
    float l_t = luma(t.rgb);
    [[unroll]] for (int q = 0; q < 4; ++q) {
      int cx = tx - (q & 1), cy = ty - (q >> 1);  // the tap's place in centre q's 3x3
      if (cx < 0 || cx > 2 || cy < 0 || cy > 2) continue;  // known once unrolled
      // Depth against the centre's gradient along the offset and luminance
      // against the centre's standard deviation, in one exp; then the normal.
      float along = abs(float(cx - 1) * gx[q] + float(cy - 1) * gy[q]);
      float e = abs(z_c[q] - geo.w) / (along + eps_z[q]) + abs(l_c[q] - l_t) * inv_l[q];
      float w = exp(-e) * normal_weight(nx[q] * geo.x + ny[q] * geo.y + nz[q] * geo.z);
      w = cx == 1 && cy == 1 ? 1.0 : w;
      w = inside ? w * (kernel[cx] * kernel[cy]) : 0.0;
      sum_r[q] += w * t.r;
      sum_g[q] += w * t.g;
      sum_b[q] += w * t.b;
      sum_w[q] += w;
      sum_v[q] += w * w * t.a;
    }
  }
  [[unroll]] for (int q = 0; q < 4; ++q) {
    if (ok[q] == 0.0) continue;
    ivec2 p = base + step * ivec2(q & 1, q >> 1);
    uint i = grid_index(p);
    vec3 illum = vec3(sum_r[q], sum_g[q], sum_b[q]) / sum_w[q];
    float var = sum_v[q] / (sum_w[q] * sum_w[q]);
    uvec4 aux = aux_buffer().v[i];  // the last pass is on the image's grid
    vec3 albedo = vec3(unpackHalf2x16(aux.y), unpackHalf2x16(aux.z).x);
    if (kLast != 0u) {
      denoised_buffer().v[i].rgb = illum * albedo;
      if (kTonemap != 0u) imageStore(out_ldr, p, display_colour(illum * albedo, u.exposure));
    } else {
      dst_buffer().v[i] = vec4(illum, var);
    }
    if (kFeedback != 0u && pc.pass == 0u) imageStore(history, p, vec4(illum * albedo, imageLoad(history, p).a));
  }
}
