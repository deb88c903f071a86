// srgb.glsl: linear radiance to display sRGB, shared by the tonemap stage and
// the stages that tonemap what they write when the frame is displayed (one
// dispatch and one read of the image fewer): the denoise stage's last pass,
// or without it accumulate and the extra stage. Exposure scales by
// 2^stops, then the exact sRGB transfer function (IEC 61966-2-1) with a hard
// clip; the 8-bit quantisation happens in the rgba8 image store.

vec3 srgb_encode(vec3 linear) {
  vec3 c = clamp(linear, 0.0, 1.0);
  return mix(1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, 12.92 * c, lessThanEqual(c, vec3(0.0031308)));
}

// What the rgba8 image stores for linear colour c at exposure scale e.
vec4 display_colour(vec3 c, float e) {
  c *= e;
  // NaN fails every comparison; clamp() of NaN is undefined, so map it to black here.
  if (!(c.r >= 0.0 && c.g >= 0.0 && c.b >= 0.0)) c = max(c, vec3(0.0));
  return vec4(srgb_encode(c), 1.0);
}
