#version 460
// accumulate.comp: temporal accumulation with spatiotemporal reprojection (the
// paper's method). Per pixel: rebuild the world point from this camera's
// inverse view-projection and the first-hit distance, project it with the
// previous camera's view-projection, fetch the history there (bilinear, each
// tap checked against its stored distance), and blend. Rejected pixels start
// over from this frame's sample alone.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "shared.h"

layout(local_size_x = kTileX, local_size_y = kTileY) in;

layout(constant_id = kSpecAccumMode) const uint kMode = kAccumReproject;
layout(constant_id = kSpecAccumDebug) const uint kDebug = 0;
layout(constant_id = kSpecAccumMask) const uint kWriteMask = 1;

layout(std140, binding = kAcBindingFrame) uniform FrameBlock { FrameUniforms u; };
layout(binding = kAcBindingColour, rgba32f) uniform readonly image2D in_colour;
layout(binding = kAcBindingDistance, r32f) uniform readonly image2D in_distance;
layout(binding = kAcBindingHistIn, rgba32f) uniform readonly image2D hist_in;
layout(binding = kAcBindingCountIn, r32f) uniform readonly image2D count_in;
layout(binding = kAcBindingHistOut, rgba32f) uniform writeonly image2D hist_out;
layout(binding = kAcBindingCountOut, r32f) uniform writeonly image2D count_out;
layout(binding = kAcBindingMask, r32ui) uniform writeonly uimage2D mask_out;
layout(binding = kAcBindingDebugColour, rgba32f) uniform writeonly image2D debug_colour;
layout(binding = kAcBindingDebugDist, r32f) uniform writeonly image2D debug_dist;

// Bit tests, not isnan/isinf: those may be folded away by compilers that
// assume no NaN without explicit float controls.
bool is_finite(float x) { return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u; }
bool is_finite3(vec3 c) { return is_finite(c.x) && is_finite(c.y) && is_finite(c.z); }
bool is_sky(float t) { return floatBitsToUint(t) == 0x7f800000u; }  // +infinity

struct History {
  vec3 colour;    // accumulated
  float count;    // frames accumulated
  float distance; // history distance at the reprojected position (debug view)
  bool valid;
};

// The paper's reprojection. Camera-relative throughout: q is the hit point
// relative to the previous camera, so positions far from the origin keep
// their precision.
History reproject(ivec2 pix, float t, inout uint mask) {
  History h = History(vec3(0.0), 0.0, 0.0, false);
  vec2 size = vec2(u.width, u.height);
  // The exact ray sample 0 traced, so P is the point whose distance we have.
  vec2 ndc = (vec2(pix) + u.jitter.xy) / size * 2.0 - 1.0;
  vec3 dir = normalize((u.inv_view_proj * vec4(ndc, 1.0, 1.0)).xyz);
  bool sky = is_sky(t);
  // The sky is a point at infinity: only the direction reprojects.
  vec4 q = sky ? vec4(dir, 0.0) : vec4(dir * t + u.cam_delta.xyz, 1.0);
  vec4 clip = u.prev_view_proj * q;
  // Continuous coordinates in the previous image, with its sample positions
  // (pixel + its jitter) at integers.
  vec2 p_img = (clip.xy / clip.w * 0.5 + 0.5) * size;
  vec2 p = p_img - u.jitter.zw;
  if (!(clip.w > 0.0) || any(lessThan(p_img, vec2(0.0))) || any(greaterThan(p_img, size))) {
    mask |= kMaskOffscreen;
    return h;
  }
  float expected = sky ? 0.0 : length(q.xyz);  // |P - C_old|
  ivec2 base = ivec2(floor(p));
  vec2 f = p - vec2(base);
  vec4 taps[4];  // rgb, a = distance
  ivec2 tap_xy[4];
  float tap_w[4];
  float inv_interp = 0.0;
  bool any_sky = false;
  for (int k = 0; k < 4; ++k) {
    ivec2 o = ivec2(k & 1, k >> 1);
    tap_xy[k] = clamp(base + o, ivec2(0), ivec2(size) - 1);
    tap_w[k] = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
    taps[k] = imageLoad(hist_in, tap_xy[k]);
    inv_interp += tap_w[k] / taps[k].a;  // 1/inf = 0 for sky taps
    any_sky = any_sky || is_sky(taps[k].a);
  }
  // The paper's test, relative so that it is scale invariant. First against
  // the history distance interpolated at P's position (1/distance, which is
  // exactly affine across a plane for depth, very nearly so for distance): on a surface seen at a grazing
  // angle neighbouring pixels differ by more than the threshold although P
  // lies on the same surface. Where that fails (an edge between surfaces),
  // each tap is tested on its own and only matching taps are used.
  // A sky tap (1/inf = 0) never makes the neighbourhood continuous.
  bool continuous = !sky && !any_sky && abs(inv_interp * expected - 1.0) <= u.reject_threshold;
  float weight_sum = 0.0, best_w = -1.0;
  ivec2 best = tap_xy[0];
  for (int k = 0; k < 4; ++k) {
    float t_k = taps[k].a;
    bool same = continuous || (sky ? is_sky(t_k) : abs(t_k - expected) <= u.reject_threshold * expected);
    float w = same ? tap_w[k] : 0.0;
    h.colour += w * taps[k].rgb;
    h.distance += w > 0.0 ? w * t_k : 0.0;
    weight_sum += w;
    if (w > best_w) {
      best_w = w;
      best = tap_xy[k];
    }
  }
  // The count of the strongest matching tap (one more read, not four).
  h.count = imageLoad(count_in, best).r;
  if (weight_sum < 1e-3) {
    mask |= kMaskDistance;
    return h;
  }
  h.colour /= weight_sum;
  h.distance = sky ? t : h.distance / weight_sum;
  h.valid = true;
  return h;
}

History same_pixel(ivec2 pix) {
  vec4 c = imageLoad(hist_in, pix);
  return History(c.rgb, imageLoad(count_in, pix).r, c.a, true);
}

void accumulate_pixel(ivec2 pix) {
  vec3 c = imageLoad(in_colour, pix).rgb;
  float t = imageLoad(in_distance, pix).r;
  uint mask = 0u;

  History h = History(vec3(0.0), 0.0, 0.0, false);
  if (u.history_valid == 0u) {
    mask |= kMaskReset;
  } else {
    h = kMode == kAccumPlain ? same_pixel(pix) : reproject(pix, t, mask);
  }
  // A history of no frames (a pixel whose only sample was not finite) is none.
  h.valid = h.valid && h.count > 0.0;
  float n = h.valid ? h.count : 0.0;
  // Fixed alpha (the paper's blend), or auto: the exact running mean 1/(n+1)
  // while the camera is still, never below alpha_floor while it moves.
  float a = u.alpha > 0.0 ? u.alpha : 1.0 / (n + 1.0);
  if (u.alpha <= 0.0 && u.camera_still == 0u) a = max(a, u.alpha_floor);

  vec3 result;
  float count;
  if (!is_finite3(c)) {
    // A NaN or Inf sample never enters the history: keep the history as it was.
    mask |= kMaskNanReplaced;
    result = h.valid ? h.colour : vec3(0.0);
    count = n;
  } else if (h.valid) {
    result = mix(h.colour, c, a);
    count = n + 1.0;
  } else {
    result = c;
    count = 1.0;
  }
  imageStore(hist_out, pix, vec4(result, t));
  imageStore(count_out, pix, vec4(count));
  if (kWriteMask != 0u) imageStore(mask_out, pix, uvec4(mask | (h.valid ? kMaskAccepted : 0u)));
  if (kDebug != 0u) {
    imageStore(debug_colour, pix, vec4(h.colour, n));
    imageStore(debug_dist, pix, vec4(h.valid ? h.distance : 0.0));
  }
}

void main() {
  uint y = gl_GlobalInvocationID.y;
  uint x0 = gl_GlobalInvocationID.x * kAccumPixelsPerInvocation;
  if (y >= u.height) return;
  // Past the right edge the last column is done again (same values): cheaper
  // on llvmpipe than a branch, which it would run for every pixel anyway.
  [[unroll]] for (uint k = 0u; k < kAccumPixelsPerInvocation; ++k)
    accumulate_pixel(ivec2(min(x0 + k, u.width - 1u), y));
}
