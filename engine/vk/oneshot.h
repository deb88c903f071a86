// oneshot.h: one compute dispatch, submitted and waited for: for measurements
// and tests that run a shader outside the frame loop (the FMA ceiling, the
// intersection oracle tests), not for the renderer's frames.
#pragma once

#include <vulkan/vulkan.h>

#include <vector>

#include "vk/pipeline.h"

namespace ag::vk {

class Context;

// Binds the buffers to bindings 0, 1, ... of p's set (storage buffers), pushes
// push_bytes of push constants, dispatches groups_x workgroups, and waits. The
// shader's writes are visible to the host on return. Returns the wall time of
// the submission in seconds (submit to fence).
double run_once(const Context& ctx, const ComputePipeline& p, const std::vector<VkBuffer>& storage_buffers,
                uint32_t groups_x, const void* push = nullptr, uint32_t push_bytes = 0);

// Lavapipe's (or any device's) single-precision FMA rate, measured with
// shaders/fma_ceiling.comp: fused multiply-adds per second, the best of `runs`.
double measure_fma_rate(const Context& ctx, int runs = 3);

}  // namespace ag::vk
