// denoise.glsl: what the denoise passes share (shared.h kDenoise*): the frame
// block, the pass's push constants, the buffers read through their addresses,
// luma, and the loop over a row of pixels. Needs shared.h and guide.glsl.

layout(local_size_x = kTileX, local_size_y = kTileY) in;

layout(std140, binding = kDnBindingFrame) uniform FrameBlock { FrameUniforms u; };
layout(push_constant) uniform PassBlock { DenoisePass pc; };

// Frame-local buffers, one element a pixel, row by row.
layout(buffer_reference, std430, buffer_reference_align = 16) buffer Vec4Array { vec4 v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) buffer UVec4Array { uvec4 v[]; };
UVec4Array guide_buffer() { return UVec4Array(pc.guide_aux.xy); }
// The guide's normal and depth as prepare unpacked them (xyz the normal, w
// the depth), for the a-trous taps.
Vec4Array geometry_buffer() { return Vec4Array(pc.denoised.zw); }
UVec4Array aux_buffer() { return UVec4Array(pc.guide_aux.zw); }
Vec4Array src_buffer() { return Vec4Array(pc.src_dst.xy); }
Vec4Array dst_buffer() { return Vec4Array(pc.src_dst.zw); }
Vec4Array denoised_buffer() { return Vec4Array(pc.denoised.xy); }
// The geometry and aux of the a-trous passes' grid (the image's, or the coarse grid's).
Vec4Array grid_geometry_buffer() { return Vec4Array(pc.grid.xy); }
UVec4Array grid_aux_buffer() { return UVec4Array(pc.grid.zw); }

const vec3 kLuma = vec3(0.2126, 0.7152, 0.0722);  // Rec. 709, as accumulate's moment
float luma(vec3 c) { return dot(c, kLuma); }
bool is_sky(float t) { return floatBitsToUint(t) == 0x7f800000u; }  // +infinity
uint pixel_index(ivec2 p) { return uint(p.y) * u.width + uint(p.x); }
uint grid_index(ivec2 p) { return uint(p.y) * pc.width + uint(p.x); }  // on the pass's grid

// The normal test, max(0, n_c . n)^128 (SVGF's exponent) as seven squarings:
// llvmpipe's pow is a log and an exp.
float normal_weight(float c) {
  c = max(c, 0.0);
  c *= c; c *= c; c *= c; c *= c; c *= c; c *= c; c *= c;
  return c;
}

// What the variance of a history's mean is, as a fraction of its samples'
// variance: 1/n for the running mean of n frames, alpha / (2 - alpha) for a
// long blend of weight alpha (the sum of its weights' squares).
float mean_factor(float n) {
  float a = u.alpha > 0.0 ? u.alpha : (u.camera_still != 0u ? 0.0 : u.alpha_floor);
  return max(1.0 / max(n, 1.0), a / (2.0 - a));
}

// Each invocation does kDenoisePixelsPerInvocation pixels of a row: lavapipe
// pays a fixed cost per invocation. Past the right edge the last column is
// done again (the same values). (The a-trous pass has a main of its own.)
#ifndef DENOISE_OWN_MAIN
void denoise_pixel(ivec2 pix);
void main() {
  uint y = gl_GlobalInvocationID.y;
  uint x0 = gl_GlobalInvocationID.x * kDenoisePixelsPerInvocation;
  if (y >= u.height) return;
  [[unroll]] for (uint k = 0u; k < kDenoisePixelsPerInvocation; ++k)
    denoise_pixel(ivec2(min(x0 + k, u.width - 1u), y));
}
#endif
