#version 460
// denoise_down.comp: at half resolution, after the variance pass and before
// the a-trous passes (shared.h DenoisePass). Each 2x2 block of pixels becomes
// one pixel of the coarse grid: the geometry of its nearest pixel (at an edge
// the foreground's, which has most to lose), and the mean illumination of the
// block's pixels that lie on that pixel's surface (depth within two gradients,
// normal within about 25 degrees), whose variance is the mean of theirs over
// their count (the pixels' samples are independent). Pixels on another surface
// are left out, so no light crosses an edge; the up pass gives them back their
// own illumination. Past the right or bottom edge of an odd size the last
// column or row stands in (the same pixel counted twice).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#define DENOISE_OWN_MAIN
#include "shared.h"
#include "guide.glsl"
#include "denoise.glsl"

void main() {
  ivec2 q = ivec2(gl_GlobalInvocationID.xy);
  if (q.x >= int(pc.width) || q.y >= int(pc.height)) return;
  ivec2 size = ivec2(u.width, u.height);
  vec4 c[4], geo[4];
  vec2 grad[4];
  uint nearest = 0u;
  [[unroll]] for (uint k = 0u; k < 4u; ++k) {
    uint i = pixel_index(min(2 * q + ivec2(k & 1u, k >> 1u), size - 1));
    c[k] = src_buffer().v[i];
    geo[k] = geometry_buffer().v[i];
    grad[k] = unpackHalf2x16(aux_buffer().v[i].x);
    if (k > 0u && geo[k].w < geo[nearest].w) nearest = k;
  }
  vec4 r = geo[nearest];
  vec2 g = grad[nearest];
  vec3 sum = vec3(0.0);
  float var = 0.0, count = 0.0;
  [[unroll]] for (uint k = 0u; k < 4u; ++k) {
    // Within two gradients along the offset (and 0.2 % of the depth), as the
    // a-trous depth test; the sky (a huge depth, prepare) only with the sky.
    vec2 o = vec2(ivec2(k & 1u, k >> 1u) - ivec2(nearest & 1u, nearest >> 1u));
    bool same = abs(geo[k].w - r.w) <= 2.0 * abs(dot(o, g)) + 2e-3 * r.w && dot(geo[k].xyz, r.xyz) > 0.9;
    if (same || k == nearest) {
      sum += c[k].rgb;
      var += max(c[k].a, 0.0);
      count += 1.0;
    }
  }
  uint j = grid_index(q);
  dst_buffer().v[j] = vec4(sum / count, var / (count * count));
  grid_geometry_buffer().v[j] = r;
  // The depth gradient per coarse pixel: two pixels'. Albedo and length unused.
  grid_aux_buffer().v[j] = uvec4(packHalf2x16(2.0 * g), 0u, 0u, 0u);
}
