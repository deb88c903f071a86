// trace_pattern.glsl: which pixels the raytrace stage traces this frame
// (shared.h kTrace*, FrameUniforms.trace_pattern). Needs the frame uniforms u.

uint trace_divisor() { return u.trace_pattern & 0xffu; }
uint trace_phase() { return (u.trace_pattern >> 8) & 0xffu; }

// The raytrace dispatch's grid: the image, half as wide (half), or half as
// wide and half as high (a quarter), rounded up.
uvec2 trace_grid(uvec2 size) {
  uint d = trace_divisor();
  return d == kTraceAll ? size : d == kTraceHalf ? uvec2((size.x + 1u) / 2u, size.y) : (size + 1u) / 2u;
}

// The pixel the raytrace invocation at grid position g traces (it may lie
// past the image's right or bottom edge when the size is odd).
uvec2 traced_pixel(uvec2 g) {
  uint d = trace_divisor(), phase = trace_phase();
  if (d == kTraceAll) return g;
  if (d == kTraceHalf) return uvec2(2u * g.x + ((g.y + phase) & 1u), g.y);
  return 2u * g + uvec2(phase & 1u, phase >> 1);
}

// The geometry pass's z-th pixel of the trace grid's cell g (z < divisor - 1):
// the pattern's other pixels (half: the other colour of the checkerboard; a
// quarter: the other three pixels of every 2x2 block).
uvec2 untraced_pixel(uvec2 g, uint z) {
  uint d = trace_divisor(), phase = trace_phase();
  if (d == kTraceHalf) return uvec2(2u * g.x + ((g.y + phase + 1u) & 1u), g.y);
  uint k = z < phase ? z : z + 1u;
  return 2u * g + uvec2(k & 1u, k >> 1);
}

// Whether the raytrace stage traced pix this frame (the inverse of traced_pixel).
bool is_traced(ivec2 pix) {
  uint d = trace_divisor(), phase = trace_phase();
  if (d == kTraceAll) return true;
  if (d == kTraceHalf) return ((uint(pix.x + pix.y) + phase) & 1u) == 0u;
  return (uint(pix.x) & 1u) == (phase & 1u) && (uint(pix.y) & 1u) == (phase >> 1);
}
