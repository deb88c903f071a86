#version 460
// extra.comp: the extra-sample stage. Pixels that lost their history this
// frame (a disocclusion, a rejection), or whose history is short, were listed
// by accumulate with the samples each wants (shared.h ExtraListHeader); here
// each gets its share of the frame's budget, traced like the raytrace stage's
// samples (their own random numbers), and blended into the history accumulate
// just wrote, weighted by samples: a rejected pixel ends the frame with the
// plain mean of its S + k samples and a count of 1 + k / S frames, so the next
// frames' running mean goes on from there.
#extension GL_GOOGLE_include_directive : require

#include "shared.h"
#include "random.glsl"
#include "intersect.glsl"
#include "scatter.glsl"

layout(local_size_x = kExtraGroupSize) in;

layout(std430, binding = kExBindingList) readonly buffer ListBlock {
  ExtraListHeader header;
  uvec2 entries[];  // x pixel index, y samples wanted
};
layout(binding = kExBindingHistory, rgba32f) uniform image2D history;
layout(binding = kExBindingCount, r32f) uniform image2D count_image;
layout(binding = kExBindingMask, r32ui) uniform uimage2D mask_image;
layout(push_constant) uniform ExtraPush { uint write_mask; };

#include "trace.glsl"

// k more samples of the pixel, blended into its history. The mask gets k
// (with write_mask, on frames whose images are read back).
void add_samples(uvec2 pix, uint pixel_index, uint k) {
  vec2 size = vec2(u.width, u.height);
  vec3 sum = vec3(0.0);
  for (uint j = 0u; j < k; ++j) {
    uint rng = rng_init(u.seed, u.frame, pixel_index, kExtraSampleBase + j);
    vec2 uv = (vec2(pix) + vec2(rng_next(rng), rng_next(rng))) / size;
    vec3 dir = normalize(u.cam_top_left.xyz + uv.x * u.cam_horizontal.xyz + uv.y * u.cam_vertical.xyz);
    Hit h0;
    bool h0_valid;
    sum += trace_path(u.cam_origin.xyz, dir, rng, h0, h0_valid);
  }
  vec3 mean = sum / float(k);
  // A non-finite mean (NaN fails both comparisons) leaves the history as accumulate wrote it.
  bool finite = all(lessThan(abs(mean), vec3(3.0e38)));
  if (finite) {
    // Weighted by samples: the history holds count frames of S samples each.
    vec4 hist = imageLoad(history, ivec2(pix));
    float n = imageLoad(count_image, ivec2(pix)).r;
    float s = float(u.extra.z);
    float w = float(k) / (n * s + float(k));
    imageStore(history, ivec2(pix), vec4(mix(hist.rgb, mean, w), hist.a));
    imageStore(count_image, ivec2(pix), vec4(n + float(k) / s));
  }
  if (write_mask != 0u) {
    uint m = imageLoad(mask_image, ivec2(pix)).r;
    imageStore(mask_image, ivec2(pix), uvec4(m | (min(finite ? k : 0u, 255u) << kMaskExtraShift)));
  }
}

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= header.count) return;
  uint pixel_index = entries[i].x, want = entries[i].y;
  uvec2 pix = uvec2(pixel_index % u.width, pixel_index / u.width);
  // The pixel's share of the budget, dithered by a hash of the pixel and the
  // frame (the same for every order of the list).
  float share = float(want) * min(1.0, float(u.extra.y) / float(max(header.demand, 1u)));
  uint dither_rng = rng_init(u.seed ^ 0x9e3779b9u, u.frame, pixel_index, 0u);
  uint k = min(uint(share + rng_next(dither_rng)), u.extra.x);
  if (k > 0u) add_samples(pix, pixel_index, k);
  if (has(kFeatureCountRays))
    for (uint c = 0u; c < kRayCounts; ++c) atomicAdd(ray_count[c], rays[c]);
}
