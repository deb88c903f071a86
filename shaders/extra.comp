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
#extension GL_EXT_control_flow_attributes : require

#include "shared.h"
#include "random.glsl"
#include "intersect.glsl"
#include "scatter.glsl"

layout(local_size_x = kExtraGroupSize) in;

layout(std430, binding = kExBindingList) readonly buffer ListBlock {
  ExtraListHeader header;
  uvec4 entries[];  // shared.h kExtraPartial
};
layout(binding = kExBindingHistory, rgba32f) uniform image2D history;  // rgb colour, a frames
layout(binding = kExBindingMask, r32ui) uniform uimage2D mask_image;
layout(binding = kExBindingLdr, rgba8) uniform writeonly image2D out_ldr;  // with u.display.x
layout(push_constant) uniform ExtraPush { uint write_mask; };

#include "trace.glsl"
#include "srgb.glsl"

const vec3 kLuma = vec3(0.2126, 0.7152, 0.0722);  // Rec. 709

// Whether a partial history agrees with the pixel's fresh samples: their lumas
// within a factor of u.extra.w (as float bits), with a floor for dark pixels.
// The fresh luma is the mean of the samples' lumas clamped to twice that
// factor times the history's, so that one firefly among them (a caustic path)
// does not reject a history it would only have brightened a little.
float agree_limit(vec3 history_colour) { return 2.0 * uintBitsToFloat(u.extra.w) * (dot(history_colour, kLuma) + 0.01); }
bool agrees(vec3 history_colour, float fresh_luma) {
  float a = dot(history_colour, kLuma) + 0.01, b = fresh_luma + 0.01;
  return max(a, b) <= uintBitsToFloat(u.extra.w) * min(a, b);
}

// k more samples of the pixel, blended into its history. The mask gets k
// (with write_mask, on frames whose images are read back). A partial history
// (partial_count > 0; accumulate started the pixel again) is tested against
// the fresh mean and, if it agrees, taken back in, the fresh mean weighted by
// its samples and no less than the frame's blend weight.
void add_samples(uvec2 pix, uint pixel_index, uint k, vec3 partial_colour, float partial_count) {
  vec2 size = vec2(u.width, u.height);
  // Accumulate started a partial pixel again: its history is the frame's sample.
  vec4 hist = imageLoad(history, ivec2(pix));
  float limit = agree_limit(partial_colour);
  float luma_sum = min(dot(hist.rgb, kLuma), limit);
  vec3 sum = vec3(0.0);
  for (uint j = 0u; j < k; ++j) {
    uint rng = rng_init(u.seed, u.frame, pixel_index, kExtraSampleBase + j);
    vec2 uv = (vec2(pix) + vec2(rng_next(rng), rng_next(rng))) / size;
    vec3 dir = normalize(u.cam_top_left.xyz + uv.x * u.cam_horizontal.xyz + uv.y * u.cam_vertical.xyz);
    Hit h0;
    bool h0_valid;
    vec3 c = trace_path(u.cam_origin.xyz, dir, rng, h0, h0_valid);
    sum += c;
    luma_sum += min(dot(c, kLuma), limit);
  }
  vec3 mean = k > 0u ? sum / float(k) : vec3(0.0);
  // A non-finite mean (NaN fails both comparisons) counts as no samples.
  bool finite = all(lessThan(abs(mean), vec3(3.0e38)));
  uint used = finite ? k : 0u;
  // Without finite extra samples the test has the frame's own sample alone.
  float fresh_luma = used > 0u ? luma_sum / float(k + 1u) : min(dot(hist.rgb, kLuma), limit);
  // Weighted by samples: the history holds count frames of S samples each.
  float n = hist.a;
  float s = float(u.extra.z);
  float w = float(used) / (n * s + float(used));
  vec3 fresh = used > 0u ? mix(hist.rgb, mean, w) : hist.rgb;
  float count = n + float(used) / s;
  bool kept = false;
  if (partial_count > 0.0 && agrees(partial_colour, fresh_luma)) {
    kept = true;
    float a = u.alpha > 0.0 ? u.alpha : max(1.0 / (partial_count + 1.0), u.alpha_floor);
    fresh = mix(partial_colour, fresh, max(a, count / (partial_count + count)));
    count += partial_count;
  }
  if (used > 0u || kept) {
    imageStore(history, ivec2(pix), vec4(fresh, count));
    // With the fused tonemap accumulate displayed the history before these samples.
    if (u.display.x != 0u) imageStore(out_ldr, ivec2(pix), display_colour(fresh, u.exposure));
  }
  if (write_mask != 0u) {
    uint m = imageLoad(mask_image, ivec2(pix)).r;
    if (kept) m |= kMaskAccepted;
    imageStore(mask_image, ivec2(pix), uvec4(m | (min(used, 255u) << kMaskExtraShift)));
  }
}

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= header.count) return;
  uvec4 e = entries[i];
  uint pixel_index = e.x, want = e.y & ~kExtraPartial;
  vec2 rg = unpackHalf2x16(e.z), bn = unpackHalf2x16(e.w);
  float partial_count = (e.y & kExtraPartial) != 0u ? bn.y : 0.0;
  uvec2 pix = uvec2(pixel_index % u.width, pixel_index / u.width);
  // The pixel's share of the budget, dithered by a hash of the pixel and the
  // frame (the same for every order of the list).
  float share = float(want) * min(1.0, float(u.extra.y) / float(max(header.demand, 1u)));
  uint dither_rng = rng_init(u.seed ^ 0x9e3779b9u, u.frame, pixel_index, 0u);
  uint k = min(uint(share + rng_next(dither_rng)), u.extra.x);
  if (k > 0u || partial_count > 0.0) add_samples(pix, pixel_index, k, vec3(rg, bn.x), partial_count);
  if (has(kFeatureCountRays))
    for (uint c = 0u; c < kRayCounts; ++c) atomicAdd(ray_count[c], rays[c]);
}
