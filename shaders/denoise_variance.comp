#version 460
// denoise_variance.comp: the second pass of the denoise stage. The variance
// of each pixel's mean (its samples' variance times mean_factor), from the
// 3x3 neighbourhood where the history is too short for its moments; and the
// firefly clamp: where the history is short (a moving camera), a pixel far
// brighter than its neighbours (a caustic path of one sample) is brought down
// to their mean plus k of their sigmas, so that the a-trous passes do not
// spread it into a blotch. A long history (a still camera) is left alone.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "shared.h"
#include "guide.glsl"
#include "denoise.glsl"

// The clamp works where the history's mean has the variance of fewer than
// this many samples (mean_factor above 1/kFireflyFrames).
const float kFireflyFrames = 32.0;

void denoise_pixel(ivec2 pix) {
  uint i = pixel_index(pix);
  vec4 centre = src_buffer().v[i];
  float n = unpackHalf2x16(aux_buffer().v[i].z).y;
  float s = mean_factor(n);
  // The eight neighbours' luma: mean, mean square (inside the image only).
  float sum = 0.0, sum2 = 0.0, count = 0.0;
  [[unroll]] for (int k = 0; k < 9; ++k) {
    ivec2 o = ivec2(k % 3 - 1, k / 3 - 1);
    ivec2 q = pix + o;
    bool inside = k != 4 && all(greaterThanEqual(q, ivec2(0))) && all(lessThan(q, ivec2(u.width, u.height)));
    float l = luma(src_buffer().v[pixel_index(clamp(q, ivec2(0), ivec2(u.width, u.height) - 1))].rgb);
    sum += inside ? l : 0.0;
    sum2 += inside ? l * l : 0.0;
    count += inside ? 1.0 : 0.0;
  }
  float l_c = luma(centre.rgb);
  float mean8 = sum / count, var8 = max(0.0, sum2 / count - mean8 * mean8);
  // A short history: the spatial variance of the nine, centre included.
  float mean9 = (sum + l_c) / (count + 1.0);
  float var9 = max(0.0, (sum2 + l_c * l_c) / (count + 1.0) - mean9 * mean9);
  float var = (centre.a >= 0.0 ? centre.a : var9) * s;
  vec3 illum = centre.rgb;
  float limit = mean8 + pc.params.w * sqrt(var8);
  if (pc.params.w > 0.0 && s > 1.0 / kFireflyFrames && l_c > limit) {
    illum *= limit / l_c;
    var = min(var, var8 * s);
  }
  dst_buffer().v[i] = vec4(illum, var);
  denoised_buffer().v[i].a = var;  // the variance the filter starts from, for the frame dump
}
