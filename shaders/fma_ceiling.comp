#version 460
// fma_ceiling.comp: the device's fused multiply-add rate, the ceiling the
// raytrace stage's segments are set against (docs/performance.md). Eight
// independent vec4 chains per invocation, so no FMA waits on another's result;
// multiplier and addend come from the invocation index, so nothing folds.
layout(local_size_x = 64) in;
layout(std430, binding = 0) writeonly buffer Out { float result[]; };
layout(push_constant) uniform Push { uint iterations; };

void main() {
  float x = float(gl_GlobalInvocationID.x) * 1e-9;
  vec4 m = vec4(0.999999) - x, c = vec4(1e-7) + x;
  vec4 a0 = vec4(x), a1 = a0 + 1.0, a2 = a0 + 2.0, a3 = a0 + 3.0, a4 = a0 + 4.0, a5 = a0 + 5.0, a6 = a0 + 6.0,
       a7 = a0 + 7.0;
  for (uint i = 0u; i < iterations; ++i) {
    a0 = fma(a0, m, c);
    a1 = fma(a1, m, c);
    a2 = fma(a2, m, c);
    a3 = fma(a3, m, c);
    a4 = fma(a4, m, c);
    a5 = fma(a5, m, c);
    a6 = fma(a6, m, c);
    a7 = fma(a7, m, c);
  }
  vec4 s = a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7;
  result[gl_GlobalInvocationID.x] = s.x + s.y + s.z + s.w;
}
