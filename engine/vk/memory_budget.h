// memory_budget.h: before the size-dependent images and buffers are allocated,
// their bytes are added up and checked against what the device and the host
// can give. A driver that fails an allocation half-way may not survive it
// (lavapipe's compiler crashes inside the driver when its own memory runs out),
// so a size that cannot fit is refused up front, with the figure and the limit.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <string>

namespace ag::vk {

class Context;

// Bytes a set of resources needs.
struct MemoryNeed {
  VkDeviceSize device_local = 0;  // images and device-local buffers
  VkDeviceSize host_visible = 0;  // mapped buffers (read-back, uniforms)
  VkDeviceSize host_copies = 0;   // plain host memory the process allocates beside them (a frame's read-back copies)
};

// What the host allows this process now; 0 where there is no such limit.
struct HostMemory {
  uint64_t address_space_limit = 0;  // RLIMIT_AS (ulimit -v)
  uint64_t address_space_used = 0;   // the process's mapped size now (VmSize)
  uint64_t total = 0;                // MemTotal + SwapTotal
  uint64_t available = 0;            // MemAvailable + SwapFree
};
HostMemory host_memory();

// Headroom the driver and the host side need beyond the resources themselves
// (lavapipe's per-dispatch allocations, the EXR encoder's buffers): measured in
// docs/reliability.md.
constexpr uint64_t kHostHeadroom = 256ull << 20;

// Throws InputError (exit 2: a retry cannot help) when need exceeds a fixed
// limit (a heap's size, the machine's memory, the process's address-space
// limit), TransientError (exit 75) when it exceeds only what is free now (the
// heap's budget, the machine's available memory). what names the request in
// the message ("--size 8192x8192, reproject").
void check_memory(const Context& ctx, const MemoryNeed& need, const std::string& what);

}  // namespace ag::vk
