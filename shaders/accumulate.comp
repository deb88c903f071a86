#version 460
// accumulate.comp: temporal accumulation with spatiotemporal reprojection (the
// paper's method). Per pixel: rebuild the world point from this camera's
// inverse view-projection and the first-hit distance, project it with the
// previous camera's view-projection, fetch the history there (bilinear, each
// tap checked against the distance the previous frame's raytrace stored), and blend. Rejected pixels start
// over from this frame's sample alone. A pixel that shows a mirror or glass
// (kSpecAccumChain) is reprojected by what it shows: the point Q at the end of
// its specular chain is found again from the previous camera through the same
// chain (a Gauss-Newton solve in the old image, docs/reprojection.md), and the
// history there is taken when it shows the same chain at the same path length.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "shared.h"

layout(local_size_x = kTileX, local_size_y = kTileY) in;

layout(constant_id = kSpecAccumMode) const uint kMode = kAccumReproject;
layout(constant_id = kSpecAccumDebug) const uint kDebug = 0;
layout(constant_id = kSpecAccumMask) const uint kWriteMask = 1;
layout(constant_id = kSpecAccumChain) const uint kChain = 0;
layout(constant_id = kSpecAccumColour) const uint kColour = 0;
layout(constant_id = kSpecAccumExtra) const uint kExtra = 0;
layout(constant_id = kSpecAccumLargeScene) const uint kLarge = 0;
layout(constant_id = kSpecAccumDenoise) const uint kDenoise = 0;
const bool kLargeScene = kLarge != 0u;  // the scene in buffers with a BVH (scene_access.glsl)
bool colour_test(uint bit) { return (kColour & bit) != 0u; }
bool fast_history() { return (kColour & (kReprojClip | kReprojClamp)) != 0u; }

layout(std140, binding = kAcBindingFrame) uniform FrameBlock { FrameUniforms u; };
layout(std430, binding = kAcBindingColour) readonly buffer RawBlock { vec4 raw_colour[]; };
// The history: rgb the accumulated colour, a the frames in it; one store a pixel.
layout(binding = kAcBindingHistIn, rgba32f) uniform readonly image2D hist_in;
layout(binding = kAcBindingHistOut, rgba32f) uniform writeonly image2D hist_out;
// What the history's pixels showed is the previous frame's raytrace output,
// kept for this frame (the raytrace stage writes the other copy): its raw
// colour's distance and, at pixels with a chain, its target's length and chain.
layout(std430, binding = kAcBindingPrevColour) readonly buffer PrevRawBlock { vec4 prev_raw[]; };
layout(binding = kAcBindingPrevTarget, rgba32f) uniform readonly image2D prev_target;
layout(binding = kAcBindingPrevChain, r32ui) uniform readonly uimage2D prev_chain;
layout(binding = kAcBindingMask, r32ui) uniform writeonly uimage2D mask_out;
layout(binding = kAcBindingDebugColour, rgba32f) uniform writeonly image2D debug_colour;
layout(binding = kAcBindingDebugDist, r32f) uniform writeonly image2D debug_dist;
layout(std140, binding = kAcBindingScene) uniform SceneBlock { SceneUniforms scene; };
layout(binding = kAcBindingTarget, rgba32f) uniform readonly image2D in_target;
layout(binding = kAcBindingChain, r32ui) uniform readonly uimage2D in_chain;
layout(binding = kAcBindingDebugPos, rgba32f) uniform writeonly image2D debug_pos;
layout(binding = kAcBindingFastIn, rgba32f) uniform readonly image2D fast_in;
layout(binding = kAcBindingFastOut, rgba32f) uniform writeonly image2D fast_out;
layout(std430, binding = kAcBindingExtraList) buffer ExtraBlock {
  ExtraListHeader extra_header;
  uvec4 extra_entries[];  // shared.h kExtraPartial
};

layout(std430, binding = kAcBindingGuide) readonly buffer GuideBlock { uvec4 guide[]; };  // with kDenoise
layout(binding = kAcBindingFeaturesIn, rgba32f) uniform readonly image2D features_in;     // with kDenoise
layout(binding = kAcBindingFeaturesOut, rgba32f) uniform writeonly image2D features_out;  // with kDenoise
layout(binding = kAcBindingLdr, rgba8) uniform writeonly image2D out_ldr;                   // with u.display.x

#include "random.glsl"
#include "guide.glsl"
#include "intersect.glsl"
#include "scatter.glsl"
#include "scene_access.glsl"
#include "chain.glsl"
#include "trace_pattern.glsl"
#include "srgb.glsl"

// Bit tests, not isnan/isinf: those may be folded away by compilers that
// assume no NaN without explicit float controls.
bool is_finite(float x) { return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u; }
bool is_finite3(vec3 c) { return is_finite(c.x) && is_finite(c.y) && is_finite(c.z); }
bool is_sky(float t) { return floatBitsToUint(t) == 0x7f800000u; }  // +infinity

// The path length to what pixel q of the previous frame showed, tagged with
// its chain (chain.glsl): its first-hit distance, or where it had a chain (the
// distance negated, shared.h) its target's length, which raytrace tagged.
float history_length(ivec2 q) {
  float t = prev_raw[q.y * u.width + q.x].a;
  if (kChain == 0u) return t;
  return t < 0.0 ? imageLoad(prev_target, q).w : tagged(t, 0u);
}

struct History {
  vec3 colour;    // accumulated
  float count;    // frames accumulated
  float distance; // history distance at the reprojected position (debug view)
  bool valid;
  vec4 where;     // debug view: xy the old image position, z solver iterations, w its residual
  vec4 fast;      // the short history at the same place (with the colour tests)
  float coverage; // the part of the bilinear footprint whose taps matched (1: all)
  vec4 features;  // with kDenoise: the history's albedo and mean luma^2, resampled like the colour
};


// The previous camera's ray through continuous image position x (pixels; the
// image's corner at 0, pixel centres at +0.5), as raytrace.comp makes rays.
vec3 prev_ray(vec2 x) {
  vec2 uv = x / vec2(u.width, u.height);
  return normalize(u.prev_cam_top_left.xyz + uv.x * u.prev_cam_horizontal.xyz + uv.y * u.prev_cam_vertical.xyz);
}

// For the old camera's ray through x, replayed through the chain: how far Q is
// from the line the last segment follows (the sky: how far the last direction
// is from Q's direction). len: the path's length to Q.
vec3 chain_residual(vec2 x, uint chain, vec3 c_old, vec3 q, bool q_sky, out float len, out bool ok) {
  vec3 o = c_old, d = prev_ray(x);
  ok = follow_chain(chain, o, d, len);
  if (q_sky) return d - q;
  vec3 oq = q - o;
  float along = dot(oq, d);
  len += along;
  ok = ok && along > 0.0;
  return oq - along * d;
}

// Gauss-Newton in the old image from the guess x: the residual is a smooth
// function of x wherever the chain holds, and zero at the old pixel that saw Q
// through it. The Jacobian by forward differences (2 more replays) on the first
// step, and again on the third only where the second step was still long (a
// chord method: near the solution the Jacobian hardly changes, and each replay
// costs). Converged when the next step would be under 1e-3 px: where the
// residual just computed is already under the tolerance x stays there, so no
// replay is spent to check it again
// (the old solver took that step and replayed once more: 8 replays for the
// usual pixel, now 5).
// True when it converged and the residual, as an angle seen from the last
// vertex, is under kSolveTolerance.
const uint kSolveIterations = 6u;
const float kSolveStep = 0.05;       // px, the difference step
const float kSolveTolerance = 1e-4;  // rad, about a tenth of a pixel at 720p and 40 degrees
const float kSolveMaxMove = 8.0;     // px per step: a damped step stays in the chain's basin
const float kSolveDone = 1e-3;       // px: a step this short ends the solve
const float kSolveRefresh = 0.05;    // px: a second step longer than this refreshes the Jacobian
bool solve_chain(inout vec2 x, uint chain, vec3 c_old, vec3 q, bool q_sky, out float len, out vec2 stats) {
  stats = vec2(0.0);
  vec3 jx = vec3(0.0), jy = vec3(0.0);
  float a = 0.0, b = 0.0, c = 0.0, det = 0.0;
  float last_move = 0.0;
  for (uint it = 0u; it <= kSolveIterations; ++it) {
    bool ok0;
    vec3 r = chain_residual(x, chain, c_old, q, q_sky, len, ok0);
    if (!ok0) return false;
    if (it == 0u || (it == 2u && last_move > kSolveRefresh)) {
      bool okx, oky;
      float lx, ly;
      jx = (chain_residual(x + vec2(kSolveStep, 0.0), chain, c_old, q, q_sky, lx, okx) - r) / kSolveStep;
      jy = (chain_residual(x + vec2(0.0, kSolveStep), chain, c_old, q, q_sky, ly, oky) - r) / kSolveStep;
      if (!(okx && oky)) return false;
      a = dot(jx, jx);
      b = dot(jx, jy);
      c = dot(jy, jy);
      det = a * c - b * b;
      if (!(det > 0.0)) return false;
    }
    vec2 g = vec2(dot(jx, r), dot(jy, r));
    vec2 step = -vec2(c * g.x - b * g.y, a * g.y - b * g.x) / det;
    float moved = length(step);
    // Converged, or out of steps: the residual just computed decides. Seen
    // through a curved mirror a step of 1e-3 px can still move the residual by
    // more than the tolerance: then the last step is taken and checked.
    if (moved < kSolveDone || it == kSolveIterations) {
      stats.y = length(r) / (q_sky ? 1.0 : max(len, 1e-30));
      if (stats.y < kSolveTolerance || moved >= kSolveDone) return stats.y < kSolveTolerance;
      x += step;
      r = chain_residual(x, chain, c_old, q, q_sky, len, ok0);
      stats.y = length(r) / (q_sky ? 1.0 : max(len, 1e-30));
      return ok0 && stats.y < kSolveTolerance;
    }
    if (moved > kSolveMaxMove) step *= kSolveMaxMove / moved;
    x += step;
    last_move = moved;
    stats.x = float(it + 1u);
  }
  return false;  // not reached
}

// The paper's reprojection, and through the chain for mirror and glass pixels.
// Camera-relative throughout for the first hit: q is the hit point relative to
// the previous camera, so positions far from the origin keep their precision.
// t is the first-hit distance, target and chain this frame's (shared.h kChain*).
History reproject(ivec2 pix, float t, vec4 target, uint chain, inout uint mask) {
  History h = History(vec3(0.0), 0.0, 0.0, false, vec4(-1.0), vec4(0.0), 0.0, vec4(0.0));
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
  bool behind = !(clip.w > 0.0);
  float expected = sky ? 0.0 : length(q.xyz);  // |P - C_old|
  if (kChain != 0u && chain != 0u) {
    // What the pixel shows lies at the end of its chain: find the old image
    // position whose ray, through the same chain, reaches Q. The first hit's
    // reprojection is the guess (exact for a still camera).
    mask |= kMaskChain;
    sky = is_sky(target.w);
    vec3 c_old = u.cam_origin.xyz - u.cam_delta.xyz;
    vec3 q_world = sky ? target.xyz : u.cam_origin.xyz + target.xyz;
    vec2 x = behind ? vec2(pix) + u.jitter.xy : p_img;
    vec2 stats;
    float len;
    bool solved = (chain & kChainTooLong) == 0u && solve_chain(x, chain, c_old, q_world, sky, len, stats);
    h.where = vec4(x, stats);
    if (!solved) {
      mask |= kMaskSolveFailed;
      return h;
    }
    p_img = x;
    behind = false;
    expected = sky ? 0.0 : len;
  }
  h.where.xy = p_img;
  vec2 p = p_img - u.jitter.zw;
  if (behind || any(lessThan(p_img, vec2(0.0))) || any(greaterThan(p_img, size))) {
    mask |= kMaskOffscreen;
    return h;
  }
  ivec2 base = ivec2(floor(p));
  vec2 f = p - vec2(base);
  vec4 taps[4];  // rgb colour, a frames
  float tap_len[4];  // the path's length to what the pixel showed (history_length)
  ivec2 tap_xy[4];
  float tap_w[4];
  float inv_interp = 0.0;
  bool any_sky = false;
  for (int k = 0; k < 4; ++k) {
    ivec2 o = ivec2(k & 1, k >> 1);
    tap_xy[k] = clamp(base + o, ivec2(0), ivec2(size) - 1);
    tap_w[k] = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
    taps[k] = imageLoad(hist_in, tap_xy[k]);
    tap_len[k] = history_length(tap_xy[k]);
    inv_interp += tap_w[k] / tap_len[k];  // 1/inf = 0 for sky taps
    any_sky = any_sky || is_sky(tap_len[k]);
  }
  // The paper's test, relative so that it is scale invariant. First against
  // the history distance interpolated at P's position (1/distance, which is
  // exactly affine across a plane for depth, very nearly so for distance): on a surface seen at a grazing
  // angle neighbouring pixels differ by more than the threshold although P
  // lies on the same surface. Where that fails (an edge between surfaces),
  // each tap is tested on its own and only matching taps are used.
  // A sky tap (1/inf = 0) never makes the neighbourhood continuous.
  bool continuous = !sky && !any_sky && abs(inv_interp * expected - 1.0) <= u.reject_threshold;
  uint tag = chain_tag(chain);
  if (kChain != 0u)
    for (int k = 0; k < 4; ++k) continuous = continuous && tag_of(tap_len[k]) == tag;
  float weight_sum = 0.0, best_w = -1.0;
  ivec2 best = tap_xy[0];
  for (int k = 0; k < 4; ++k) {
    float t_k = tap_len[k];
    bool same = continuous || (sky ? is_sky(t_k)
                                   : abs(t_k - expected) <= u.reject_threshold * expected &&
                                         (kChain == 0u || tag_of(t_k) == tag));
    float w = same ? tap_w[k] : 0.0;
    h.colour += w * taps[k].rgb;
    if (fast_history()) h.fast += w * imageLoad(fast_in, tap_xy[k]);
    if (kDenoise != 0u) h.features += w * imageLoad(features_in, tap_xy[k]);
    h.distance += w > 0.0 ? w * t_k : 0.0;
    weight_sum += w;
    if (w > best_w) {
      best_w = w;
      best = tap_xy[k];
      h.count = taps[k].a;  // the count of the strongest matching tap
    }
  }
  if (weight_sum < 1e-3) {
    mask |= kMaskDistance;
    return h;
  }
  // The history there must show the same chain: after the camera moved, a
  // mirror may show another object at the same path length. Tags already
  // matched (0 for no chain), so only chain pixels read it, at a tap that
  // had a chain and so had its entry written by last frame's raytrace.
  if (kChain != 0u && chain != 0u && imageLoad(prev_chain, best).r != chain) {
    mask |= kMaskChainMismatch;
    return h;
  }
  h.coverage = weight_sum;
  h.colour /= weight_sum;
  h.fast /= weight_sum;
  h.features /= weight_sum;
  h.distance = sky ? kInfinity : h.distance / weight_sum;
  h.valid = true;
  return h;
}

History same_pixel(ivec2 pix) {
  vec4 c = imageLoad(hist_in, pix);
  vec4 fast = fast_history() ? imageLoad(fast_in, pix) : vec4(0.0);
  vec4 features = kDenoise != 0u ? imageLoad(features_in, pix) : vec4(0.0);
  float distance = kDebug != 0u ? history_length(pix) : 0.0;  // the debug view's alone
  return History(c.rgb, c.a, distance, true, vec4(vec2(pix) + u.jitter.zw, 0.0, 0.0), fast, 1.0, features);
}

// YCoCg: luma and two chroma axes, in which a box follows colours better
// than in RGB (Karis, "High quality temporal supersampling", 2014).
vec3 to_ycocg(vec3 c) { return vec3(0.25 * c.r + 0.5 * c.g + 0.25 * c.b, 0.5 * c.r - 0.5 * c.b, -0.25 * c.r + 0.5 * c.g - 0.25 * c.b); }
vec3 from_ycocg(vec3 y) { return vec3(y.x + y.y - y.z, y.x + y.z, y.x - y.y - y.z); }

// The history clipped to the box mean +- gamma sigma about a mean (YCoCg):
// what geometry cannot catch (a highlight that moved over a surface) leaves
// the history outside the box of what the pixel shows now. The box is clipped
// toward its centre along the line from it, so the history's hue survives.
vec3 clip_to_box(vec3 history, vec3 mean, float sigma) {
  vec3 hy = to_ycocg(history), my = to_ycocg(mean);
  vec3 half_box = vec3(u.colour_test.x * sigma) + 1e-4 * max(my.x, 1e-4);
  vec3 off = hy - my;
  vec3 ratio = abs(off) / half_box;
  float m = max(ratio.x, max(ratio.y, ratio.z));
  return m > 1.0 ? from_ycocg(my + off / m) : history;
}

// This frame's 3x3 neighbourhood: mean and luma sigma (kReprojNeighbourhood).
vec4 neighbourhood(ivec2 pix) {
  vec3 sum = vec3(0.0);
  float sum2 = 0.0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      ivec2 q = clamp(pix + ivec2(dx, dy), ivec2(0), ivec2(u.width, u.height) - 1);
      vec3 c = raw_colour[q.y * u.width + q.x].rgb;
      c = is_finite3(c) ? c : vec3(0.0);
      sum += c;
      float y = to_ycocg(c).x;
      sum2 += y * y;
    }
  vec3 mean = sum / 9.0;
  float my = to_ycocg(mean).x;
  return vec4(mean, sqrt(max(0.0, sum2 / 9.0 - my * my)));
}

// Lists the pixel for the extra-sample stage (extra.comp) when its history,
// after this frame, is worth fewer than 1 + extra.x / S frames: it wants what
// it lacks, in samples, at most extra.x. have: frames in its history after
// this frame's blend (1 for a pixel that lost its history). A partial history
// (partial_count > 0) wants extra.x and goes with the entry, to be tested.
void request_extra(ivec2 pix, float have, vec3 partial_colour, float partial_count) {
  float s = float(u.extra.z);
  float lack = (1.0 + float(u.extra.x) / s - have) * s;
  uint want = uint(clamp(ceil(lack), 0.0, float(u.extra.x)));
  bool partial = partial_count > 0.0;
  if (partial) want = u.extra.x;
  if (want == 0u) return;
  uint i = atomicAdd(extra_header.count, 1u);
  // Half precision holds the history to 1 part in 2000, well under its noise.
  vec4 h = min(vec4(partial_colour, partial_count), vec4(65504.0));
  extra_entries[i] = uvec4(uint(pix.y) * u.width + uint(pix.x), want | (partial ? kExtraPartial : 0u),
                           packHalf2x16(h.rg), packHalf2x16(h.ba));
  atomicAdd(extra_header.demand, want);
  atomicMax(extra_header.groups_x, i / kExtraGroupSize + 1u);
}

// The pixel's own geometry from this frame's raytrace output, and its history
// (h.valid: a history of at least one frame was found). raw_distance: the raw colour's
// alpha. With chains a pixel is reprojected by the length of the path to what
// it shows (target.w), which is the first-hit distance t where there is no
// specular vertex. A negative distance marks a pixel with a chain (shared.h):
// only those read the target and chain images, which only they wrote.
History fetch_history(ivec2 pix, float raw_distance, out float t, out vec4 target, out uint chain, inout uint mask) {
  t = raw_distance;
  target = vec4(0.0, 0.0, 0.0, t);
  chain = 0u;
  if (kChain != 0u && t < 0.0) {
    t = -t;
    target = imageLoad(in_target, pix);
    chain = imageLoad(in_chain, pix).r;
  }
  History h = History(vec3(0.0), 0.0, 0.0, false, vec4(-1.0), vec4(0.0), 0.0, vec4(0.0));
  if (u.history_valid == 0u) {
    mask |= kMaskReset;
  } else {
    h = kMode == kAccumPlain ? same_pixel(pix) : reproject(pix, t, target, chain, mask);
  }
  // A history of no frames (a pixel whose only sample was not finite) is none.
  h.valid = h.valid && h.count > 0.0;
  return h;
}

// What a pixel's accumulate leaves: its new history (colour and count, one
// store; the short history and the features where they are kept), the mask on
// read-back frames, on dumped frames the history as it was fetched (its
// frames shown_count; its distance where fetched), and with the fused tonemap
// the displayed pixel of the new history (tonemap.comp's bytes).
void store_pixel(ivec2 pix, vec3 result, float count, vec4 fast, vec4 features, uint mask, History h,
                 float shown_count, bool fetched) {
  if (fast_history()) imageStore(fast_out, pix, fast);
  if (kDenoise != 0u) imageStore(features_out, pix, features);
  imageStore(hist_out, pix, vec4(result, count));
  if (u.display.x != 0u) imageStore(out_ldr, pix, display_colour(result, u.exposure));
  if (kWriteMask != 0u) imageStore(mask_out, pix, uvec4(mask | (h.valid ? kMaskAccepted : 0u)));
  if (kDebug != 0u) {
    imageStore(debug_colour, pix, vec4(h.colour, shown_count));
    imageStore(debug_dist, pix, vec4(fetched ? h.distance : 0.0));
    imageStore(debug_pos, pix, h.where);
  }
}

// primary: false where the pixel is done again past the right edge (see main).
void accumulate_pixel(ivec2 pix, bool primary) {
  vec4 raw = raw_colour[pix.y * u.width + pix.x];
  vec3 c = raw.rgb;
  float t;
  vec4 target;
  uint chain;
  uint mask = 0u;
  History h = fetch_history(pix, raw.a, t, target, chain, mask);
  float n = h.valid ? h.count : 0.0;
  // Fixed alpha (the paper's blend), or auto: the exact running mean 1/(n+1)
  // while the camera is still, never below alpha_floor while it moves.
  float a = u.alpha > 0.0 ? u.alpha : 1.0 / (n + 1.0);
  if (u.alpha <= 0.0 && u.camera_still == 0u) a = max(a, u.alpha_floor);
  // With extra samples: where only part of the bilinear footprint matched (a
  // silhouette the camera moves past: the rest of the footprint is newly
  // revealed), that part's history may belong to a neighbour of another
  // radiance (lit ground beside a shadow), or to the same surface. The pixel
  // starts again here, and the extra stage, with its extra samples, keeps the
  // history only if its colour agrees with them (docs/reprojection.md):
  // rejecting every partial history (by its coverage alone) cost more error
  // over the image than it saved at the revealed pixels.
  // Not for a pixel with a specular chain: its taps are tested by the path
  // length through the chain, which varies across a curved mirror's
  // footprint, so a partial match there is no silhouette (testing them made
  // mirror and glass pixels 7x worse in the report).
  bool extra = kExtra != 0u && kMode == kAccumReproject && u.extra.x > 0u;
  vec3 partial_colour = vec3(0.0);
  float partial_count = 0.0;
  if (extra && h.valid && h.coverage < 0.999 && chain == 0u && is_finite3(c)) {
    partial_colour = h.colour;
    partial_count = n * h.coverage;
    h.valid = false;
    n = 0.0;
    mask |= kMaskPartial;  // extra.comp adds kMaskAccepted if the history is kept
  }
  if (extra && primary && is_finite3(c)) request_extra(pix, h.valid ? n + 1.0 : 1.0, partial_colour, partial_count);

  // The colour tests, on frames that reproject (a moving camera; a still
  // camera takes the plain pipeline, so a converged still image is untouched).
  vec3 c_long = c;
  bool finite = is_finite3(c);
  float y_new = to_ycocg(c).x;
  if (kMode == kAccumReproject && h.valid && finite) {
    bool trusted = n >= u.colour_test.w;
    float fast_y = to_ycocg(h.fast.rgb).x;
    float sigma = sqrt(max(0.0, h.fast.a - fast_y * fast_y));
    if (colour_test(kReprojClip) && trusted) h.colour = clip_to_box(h.colour, h.fast.rgb, sigma);
    if (colour_test(kReprojNeighbourhood)) {
      vec4 nb = neighbourhood(pix);
      h.colour = clip_to_box(h.colour, nb.rgb, nb.a);
    }
    // A firefly (a caustic path of one sample) would stay for about 1/alpha
    // frames: the long history takes it clamped to k times the short
    // history's luma. The short history itself takes it whole.
    float limit = u.colour_test.y * max(fast_y, 1e-4);
    if (colour_test(kReprojClamp) && trusted && y_new > limit) c_long = c * (limit / y_new);
  }

  vec3 result;
  float count;
  vec4 fast = vec4(c, y_new * y_new);
  // The denoise stage's features: this frame's albedo and the luma's square
  // (Rec. 709 luma, as the denoise passes take it), blended like the colour,
  // so the colour divided by the albedo is the mean illumination and the
  // moment gives the samples' variance.
  vec4 features = vec4(0.0);
  if (kDenoise != 0u) {
    float y_lum = dot(c_long, vec3(0.2126, 0.7152, 0.0722));
    features = vec4(guide_albedo(guide[pix.y * u.width + pix.x]), y_lum * y_lum);
  }
  if (!finite) {
    // A NaN or Inf sample never enters the history: keep the history as it was.
    mask |= kMaskNanReplaced;
    result = h.valid ? h.colour : vec3(0.0);
    count = n;
    fast = h.valid ? h.fast : vec4(0.0);
    features = h.valid ? h.features : vec4(features.rgb, 0.0);
  } else if (h.valid) {
    result = mix(h.colour, c_long, a);
    features = mix(h.features, features, a);
    count = n + 1.0;
    // The short history: the running mean for its first frames, then the fixed weight.
    fast = mix(h.fast, fast, max(1.0 / (n + 1.0), u.colour_test.z));
  } else {
    result = c;
    count = 1.0;
  }
  // A partial footprint's history, to be tested by extra.comp, shows as fetched.
  store_pixel(pix, result, count, fast, features, mask, h, h.valid ? n : partial_count, h.valid || partial_count > 0.0);
}

// With a trace fraction below 1 (trace_pattern.glsl) a pixel not traced this
// frame has no sample of its own, but the geometry pass gave it sample 0's
// first hit, chain and guide, so it is reprojected like a traced pixel. Where
// its history holds it keeps it as it is (there is no sample to blend); where
// it lost it, it takes the mean colour of its traced neighbours (2 or 4: the
// pattern puts them beside, above and below, or diagonal to it) that show the
// same surface (spatial_estimate), a spatial estimate that counts for
// kSpatialCount frames, and asks for extra samples.
const float kSpatialCount = 0.25;

// The traced neighbours' colours, weighted by how well each one's surface
// matches the pixel's: x, the difference of their distances (and, through a
// chain, of the path lengths to what they show) in units of the rejection
// threshold, gives the weight exp(-(x^2 - x_min^2)), relative to the best
// match so that it never underflows. Another surface (x in the hundreds)
// weighs nothing beside the pixel's own; a plane seen at a grazing angle,
// where even neighbours on it differ by more than the threshold, keeps both
// sides about equal. A neighbour of another chain, or the sky beside a surface,
// does not match at all (x infinite), unless none does.
float surface_mismatch(ivec2 q, vec4 r, float t, vec4 target, uint chain) {
  if ((r.a < 0.0) != (chain != 0u)) return kInfinity;
  if (is_sky(t) || is_sky(r.a)) return is_sky(t) && is_sky(r.a) ? 0.0 : kInfinity;
  float x = abs(abs(r.a) - t) / (u.reject_threshold * t);
  if (kChain != 0u && chain != 0u) {
    if (imageLoad(in_chain, q).r != chain) return kInfinity;
    float len = imageLoad(in_target, q).w;
    if (is_sky(len) || is_sky(target.w)) return is_sky(len) && is_sky(target.w) ? x : kInfinity;
    x = max(x, abs(len - target.w) / (u.reject_threshold * target.w));
  }
  return x;
}

// found: false when no neighbour had a finite colour (the estimate is then 0
// and counts for no frames).
vec3 spatial_estimate(ivec2 pix, float t, vec4 target, uint chain, out bool found) {
  ivec2 size = ivec2(u.width, u.height);
  ivec2 offs[4] = ivec2[4](ivec2(-1, 0), ivec2(1, 0), ivec2(0, -1), ivec2(0, 1));
  if (trace_divisor() == kTraceQuarter) {
    uint phase = trace_phase();
    bool dx = (uint(pix.x) & 1u) != (phase & 1u), dy = (uint(pix.y) & 1u) != (phase >> 1);
    if (dx && dy) offs = ivec2[4](ivec2(-1, -1), ivec2(1, -1), ivec2(-1, 1), ivec2(1, 1));
    else if (dy) offs = ivec2[4](ivec2(0, -1), ivec2(0, 1), ivec2(0, -1), ivec2(0, 1));
    else offs = ivec2[4](ivec2(-1, 0), ivec2(1, 0), ivec2(-1, 0), ivec2(1, 0));
  }
  vec3 colour[4];
  float x[4];
  float x_min = kInfinity;
  vec3 all = vec3(0.0);
  float n_all = 0.0;
  for (uint k = 0u; k < 4u; ++k) {
    ivec2 q = pix + offs[k];
    x[k] = kInfinity;
    colour[k] = vec3(0.0);
    if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
    vec4 r = raw_colour[q.y * u.width + q.x];
    if (!is_finite3(r.rgb)) continue;
    colour[k] = r.rgb;
    all += r.rgb;
    n_all += 1.0;
    x[k] = surface_mismatch(q, r, t, target, chain);
    x_min = min(x_min, x[k]);
  }
  found = n_all > 0.0;
  if (x_min == kInfinity) return all / max(n_all, 1.0);  // no neighbour on a surface like the pixel's
  vec3 sum = vec3(0.0);
  float weights = 0.0;
  for (uint k = 0u; k < 4u; ++k) {
    float w = x[k] == kInfinity ? 0.0 : exp(-(x[k] * x[k] - x_min * x_min));
    sum += w * colour[k];
    weights += w;
  }
  return sum / weights;
}

void accumulate_untraced(ivec2 pix, bool primary) {
  float t;
  vec4 target;
  uint chain;
  uint mask = kMaskUntraced;
  History h = fetch_history(pix, raw_colour[pix.y * u.width + pix.x].a, t, target, chain, mask);

  vec3 result;
  float frames;
  vec4 fast, features = vec4(0.0);
  if (h.valid) {
    result = h.colour;
    frames = h.count;
    fast = h.fast;
    features = h.features;
  } else {
    mask |= kMaskSpatial;
    bool found;
    result = spatial_estimate(pix, t, target, chain, found);
    frames = found ? kSpatialCount : 0.0;
    float y = to_ycocg(result).x;
    fast = vec4(result, y * y);
    if (kDenoise != 0u) {
      float y_lum = dot(result, vec3(0.2126, 0.7152, 0.0722));
      features = vec4(guide_albedo(guide[pix.y * u.width + pix.x]), y_lum * y_lum);
    }
  }
  // Extra samples only where the history was lost: one that holds gets the
  // pixel's own sample within the pattern's cycle (asking here too, for every
  // short history, took the extra stage from 2 to 5 ms a 640x360 frame).
  if (kExtra != 0u && kMode == kAccumReproject && u.extra.x > 0u && primary && !h.valid)
    request_extra(pix, frames, vec3(0.0), 0.0);

  store_pixel(pix, result, frames, fast, features, mask, h, h.valid ? h.count : 0.0, h.valid);
}

void main() {
  uint y = gl_GlobalInvocationID.y;
  uint x0 = gl_GlobalInvocationID.x * kAccumPixelsPerInvocation;
  if (y >= u.height) return;
  // Past the right edge the last column is done again (same values): cheaper
  // on llvmpipe than a branch, which it would run for every pixel anyway.
  [[unroll]] for (uint k = 0u; k < kAccumPixelsPerInvocation; ++k) {
    ivec2 pix = ivec2(min(x0 + k, u.width - 1u), y);
    if (is_traced(pix)) accumulate_pixel(pix, x0 + k < u.width);
    else accumulate_untraced(pix, x0 + k < u.width);
  }
}
