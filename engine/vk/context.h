// context.h: the Vulkan instance, the chosen physical device, the logical device
// and its one compute queue. Everything else borrows these handles; the Context
// outlives every other engine object.
#pragma once

#include <vulkan/vulkan.h>

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "vk/pipeline_cache.h"

namespace ag::vk {

// The calls a fault can be injected into: device-local and host-visible memory
// allocations (VK_ERROR_OUT_OF_DEVICE_MEMORY, VK_ERROR_OUT_OF_HOST_MEMORY) and a
// frame's queue submit (VK_ERROR_DEVICE_LOST).
enum class Fault { kDeviceAlloc = 0, kHostAlloc = 1, kSubmit = 2 };
constexpr int kFaultKinds = 3;

struct ContextOptions {
  std::string device;       // "" = automatic; else an index or a substring of the device name
  bool validation = false;  // VK_LAYER_KHRONOS_validation with synchronization validation
  // Presentation (the window only): instance extensions the surface needs, and
  // a function that makes the surface once the instance exists. The chosen
  // queue must then also present to it, and VK_KHR_swapchain is enabled.
  std::vector<std::string> instance_extensions;
  std::function<VkSurfaceKHR(VkInstance)> create_surface;
  // The on-disk pipeline cache's folder: "" the default, "none" no file.
  std::string cache_dir;
  // Debug (--debug-fail): the n-th (1-based; 0 never) call of a kind fails as
  // if memory ran out or the device was lost, to test those paths.
  uint32_t fail_at[kFaultKinds] = {};  // indexed by Fault
};

struct DeviceInfo {
  uint32_t index = 0;
  std::string name;
  std::string type;    // "discrete", "integrated", "cpu", ...
  std::string driver;  // driver name and info
  uint32_t api_version = 0;
  VkDriverId driver_id = VkDriverId(0);
  bool usable = false;  // has a compute queue, Vulkan 1.2, synchronization2 and bufferDeviceAddress
};

// Lists the physical devices; throws DeviceError when there is no Vulkan at all.
std::vector<DeviceInfo> list_devices();

// Lavapipe before Mesa 25 runs both sides of every branch and stops loops after
// 65535 iterations: about 2x slower on our shaders (docs/performance.md). Returns
// the one-line warning for such a driver, "" for every other one.
std::string outdated_driver_warning(VkDriverId driver_id, const std::string& driver_info);

class Context {
 public:
  explicit Context(const ContextOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;
  VkSurfaceKHR surface = VK_NULL_HANDLE;  // only with ContextOptions::create_surface
  uint32_t queue_family = 0;
  VkPhysicalDeviceProperties properties{};
  VkPhysicalDeviceMemoryProperties memory{};
  std::string driver_info;
  VkDriverId driver_id = VkDriverId(0);
  float timestamp_period_ns = 1.0f;  // 0 when the queue has no timestamps
  // Set when a frame outlived the watchdog (HungError): its work may still be
  // running, so the destructor leaves the device as it is (the process exits).
  bool abandoned = false;
  bool validation = false;

  // Validation messages seen so far (warnings and errors); the CLI fails on any.
  uint32_t validation_messages() const { return messages_.load(); }

  // Core in 1.3, VK_KHR_synchronization2 on 1.2: resolved once here.
  PFN_vkCmdPipelineBarrier2 cmd_pipeline_barrier2 = nullptr;
  PFN_vkCmdWriteTimestamp2 cmd_write_timestamp2 = nullptr;
  PFN_vkQueueSubmit2 queue_submit2 = nullptr;

  uint32_t find_memory_type(uint32_t type_bits, VkMemoryPropertyFlags wanted) const;

  // VK_EXT_memory_budget is enabled: vkGetPhysicalDeviceMemoryProperties2
  // reports each heap's budget and usage (vk/memory_budget.h).
  bool memory_budget = false;

  // Counts the calls of that kind; true when this one is the one to fail.
  bool inject(Fault f) const;

  // Every pipeline is created through this cache; saved when the context goes.
  PipelineCache pipeline_cache;

 private:
  static VKAPI_ATTR VkBool32 VKAPI_CALL on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                   VkDebugUtilsMessageTypeFlagsEXT type,
                                                   const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                   void* user);
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  std::atomic<uint32_t> messages_{0};
  uint32_t fail_at_[kFaultKinds] = {};
  mutable uint32_t calls_[kFaultKinds] = {};
};

}  // namespace ag::vk
