// intersect.glsl: analytic ray/sphere and ray/plane tests. Directions are unit
// length, so the distance t is in world units.

#define kInfinity uintBitsToFloat(0x7f800000u)

// Ray/sphere in the numerically stable form of Ray Tracing Gems, chapter 7:
// the discriminant from the perpendicular offset (not b^2 - 4ac, which cancels
// catastrophically for small spheres far away), and the second root from
// c / q (Vieta) so neither root suffers subtraction of near-equal values.
// Returns the nearest t in (t_min, t_max), or kInfinity.
float intersect_sphere(vec3 origin, vec3 dir, vec3 center, float radius, float t_min, float t_max) {
  vec3 f = origin - center;
  float b = dot(f, dir);
  vec3 l = f - b * dir;
  float r2 = radius * radius;
  float disc = r2 - dot(l, l);
  if (disc < 0.0) return kInfinity;
  float c = dot(f, f) - r2;
  float q = -b - (b >= 0.0 ? sqrt(disc) : -sqrt(disc));
  float t0 = c / q;
  float t1 = q;
  // A compare and a select, not min and max: llvmpipe lowers those with IEEE
  // NaN rules (three instructions on x86 for one), and these are std::min and
  // std::max of the CPU mirror (engine/scene/bvh.cpp), NaN cases included.
  float near_t = t1 < t0 ? t1 : t0;
  float far_t = t0 < t1 ? t1 : t0;
  if (near_t > t_min && near_t < t_max) return near_t;
  if (far_t > t_min && far_t < t_max) return far_t;
  return kInfinity;
}

// Plane dot(n, p) = d. Rays parallel to it miss (the division gives +-inf or NaN,
// both rejected by the range test).
float intersect_plane(vec3 origin, vec3 dir, vec3 n, float d, float t_min, float t_max) {
  float t = (d - dot(n, origin)) / dot(n, dir);
  return (t > t_min && t < t_max) ? t : kInfinity;
}
