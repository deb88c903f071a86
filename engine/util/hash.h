// hash.h: the PCG output hash (O'Neill's RXS-M-XS) the host uses to draw
// per-seed and per-frame choices: frame_jitter's rotation, trace_phase's order.
#pragma once

#include <cstdint>

namespace ag {

inline uint32_t pcg_hash(uint32_t v) {
  uint32_t h = v * 747796405u + 2891336453u;
  h = ((h >> ((h >> 28u) + 4u)) ^ h) * 277803737u;
  return (h >> 22u) ^ h;
}

}  // namespace ag
