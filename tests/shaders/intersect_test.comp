#version 460
// intersect_test.comp: runs the renderer's own ray/sphere function on a list
// of rays, for the precision test against a double-precision CPU oracle.
#extension GL_GOOGLE_include_directive : require

#include "intersect.glsl"

layout(local_size_x = 64) in;

struct Query {
  vec4 origin;         // xyz
  vec4 dir;            // xyz, unit length
  vec4 center_radius;  // xyz centre, w radius
};

layout(std430, binding = 0) readonly buffer Queries { Query queries[]; };
layout(std430, binding = 1) writeonly buffer Results { float t[]; };

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= uint(queries.length())) return;
  Query q = queries[i];
  t[i] = intersect_sphere(q.origin.xyz, q.dir.xyz, q.center_radius.xyz, q.center_radius.w, 0.0, kInfinity);
}
