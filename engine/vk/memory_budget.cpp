#include "vk/memory_budget.h"

#include <sys/resource.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "util/error.h"
#include "vk/context.h"
#include "vk/resources.h"

namespace ag::vk {
namespace {

// "Key:   123 kB" lines of /proc/meminfo or /proc/self/status, in bytes (0 when absent).
uint64_t proc_field(const char* file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line))
    if (line.compare(0, key.size() + 1, key + ":") == 0) {
      std::istringstream fields(line.substr(key.size() + 1));
      uint64_t kb = 0;
      fields >> kb;
      return kb * 1024;
    }
  return 0;
}

}  // namespace

HostMemory host_memory() {
  HostMemory h;
  rlimit as{};
  if (getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY) h.address_space_limit = as.rlim_cur;
  h.address_space_used = proc_field("/proc/self/status", "VmSize");
  h.total = proc_field("/proc/meminfo", "MemTotal") + proc_field("/proc/meminfo", "SwapTotal");
  h.available = proc_field("/proc/meminfo", "MemAvailable") + proc_field("/proc/meminfo", "SwapFree");
  return h;
}

void check_memory(const Context& ctx, const MemoryNeed& need, const std::string& what) {
  VkPhysicalDeviceMemoryBudgetPropertiesEXT budget{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_BUDGET_PROPERTIES_EXT};
  VkPhysicalDeviceMemoryProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_PROPERTIES_2};
  if (ctx.memory_budget) props.pNext = &budget;
  vkGetPhysicalDeviceMemoryProperties2(ctx.physical, &props);
  const VkPhysicalDeviceMemoryProperties& mem = props.memoryProperties;

  // Each heap's share: device-local resources in the heap of the device-local
  // type, mapped buffers in the host-visible type's (one heap on lavapipe and
  // most integrated GPUs).
  VkDeviceSize per_heap[VK_MAX_MEMORY_HEAPS] = {};
  per_heap[mem.memoryTypes[ctx.find_memory_type(~0u, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT)].heapIndex] +=
      need.device_local;
  per_heap[mem.memoryTypes[ctx.find_memory_type(~0u, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT |
                                                          VK_MEMORY_PROPERTY_HOST_COHERENT_BIT)]
               .heapIndex] += need.host_visible;
  for (uint32_t h = 0; h < mem.memoryHeapCount; ++h) {
    const VkDeviceSize n = per_heap[h];
    if (n == 0) continue;
    if (n > mem.memoryHeaps[h].size)
      throw InputError(what + ": the images and buffers need " + byte_size(n) + " of memory heap " + std::to_string(h) +
                       ", which has " + byte_size(mem.memoryHeaps[h].size) + " on " + ctx.properties.deviceName);
    if (ctx.memory_budget && budget.heapBudget[h] > 0) {
      const VkDeviceSize used = budget.heapUsage[h], cap = budget.heapBudget[h];
      const VkDeviceSize left = cap > used ? cap - used : 0;
      if (n > left)
        throw TransientError(what + ": the images and buffers need " + byte_size(n) + " of memory heap " +
                             std::to_string(h) + ", and its budget leaves " + byte_size(left) + " free now");
    }
  }

  // The host: what the process maps (mapped buffers, the frame's copies) and,
  // on a CPU device, the device's memory too, plus headroom.
  const bool cpu = ctx.properties.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
  const uint64_t host = need.host_visible + need.host_copies + (cpu ? need.device_local : 0) + kHostHeadroom;
  const HostMemory hm = host_memory();
  if (hm.address_space_limit > 0) {
    const uint64_t left = hm.address_space_limit > hm.address_space_used
                              ? hm.address_space_limit - hm.address_space_used : 0;
    if (host > left)
      throw InputError(what + ": needs " + byte_size(host) + " more of this process's address space (" +
                       (cpu ? "the device's memory is host memory, " : "") + byte_size(kHostHeadroom) +
                       " of it headroom), but its limit (ulimit -v) of " + byte_size(hm.address_space_limit) +
                       " leaves " + byte_size(left));
  }
  if (hm.total > 0 && host > hm.total)
    throw InputError(what + ": needs " + byte_size(host) + " of host memory, more than this machine has (" +
                     byte_size(hm.total) + " with swap)");
  if (hm.available > 0 && host > hm.available)
    throw TransientError(what + ": needs " + byte_size(host) + " of host memory, and " + byte_size(hm.available) +
                         " is available now");
}

}  // namespace ag::vk
