#include "vk/context.h"

#include <dlfcn.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "util/error.h"
#include "vk/check.h"

namespace ag::vk {
namespace {

const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

#ifdef AFTERGLOW_SANITIZE
// The loader unloads the driver and the layers when the instance goes; their
// leaks would then be reported against "<unknown module>" and could not be
// told from ours. Keeping them mapped lets tests/lsan.supp name them.
void keep_driver_libraries_mapped() {
  for (const char* lib : {"libvulkan_lvp.so", "libVkLayer_khronos_validation.so"}) dlopen(lib, RTLD_NOW | RTLD_NODELETE);
}
#endif

bool has_layer(const char* name) {
  uint32_t count = 0;
  VK_CHECK(vkEnumerateInstanceLayerProperties(&count, nullptr));
  std::vector<VkLayerProperties> layers(count);
  VK_CHECK(vkEnumerateInstanceLayerProperties(&count, layers.data()));
  for (const auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

VkInstance create_instance(bool validation, const VkDebugUtilsMessengerCreateInfoEXT* messenger,
                           const std::vector<std::string>& wanted_extensions = {}) {
#ifdef AFTERGLOW_SANITIZE
  keep_driver_libraries_mapped();
#endif
  uint32_t loader_version = VK_API_VERSION_1_0;
  if (vkEnumerateInstanceVersion(&loader_version) != VK_SUCCESS || loader_version < VK_API_VERSION_1_2)
    throw DeviceError("the Vulkan loader supports only Vulkan 1.0/1.1; Afterglow needs 1.2");

  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "afterglow";
  app.pEngineName = "afterglow";
  app.apiVersion = VK_API_VERSION_1_3;

  std::vector<const char*> layers, extensions;
  for (const auto& e : wanted_extensions) extensions.push_back(e.c_str());
  // Synchronization validation finds missing barriers; the tests run with it.
  VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
  VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  features.enabledValidationFeatureCount = 1;
  features.pEnabledValidationFeatures = enables;

  VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  info.pApplicationInfo = &app;
  if (validation) {
    if (!has_layer(kValidationLayer))
      throw DeviceError("--validation needs VK_LAYER_KHRONOS_validation (Debian package vulkan-validationlayers)");
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
    features.pNext = messenger;
    info.pNext = &features;
  }
  info.enabledLayerCount = uint32_t(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = uint32_t(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();

  VkInstance instance = VK_NULL_HANDLE;
  VkResult r = vkCreateInstance(&info, nullptr, &instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
    throw DeviceError(std::string("no Vulkan driver could be loaded (vkCreateInstance: ") + result_name(r) +
                      "); install mesa-vulkan-drivers for lavapipe");
  VK_CHECK(r);
  return instance;
}

std::string type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

// A family with compute (and, for the window, presentation to the surface):
// all stages and the present blit run on that one queue.
int compute_queue_family(VkPhysicalDevice pd, VkSurfaceKHR surface = VK_NULL_HANDLE) {
  uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &count, families.data());
  for (uint32_t i = 0; i < count; ++i) {
    if (!(families[i].queueFlags & VK_QUEUE_COMPUTE_BIT)) continue;
    if (surface) {
      VkBool32 present = VK_FALSE;
      if (vkGetPhysicalDeviceSurfaceSupportKHR(pd, i, surface, &present) != VK_SUCCESS || !present) continue;
    }
    return int(i);
  }
  return -1;
}

bool has_device_extension(VkPhysicalDevice pd, const char* name) {
  uint32_t count = 0;
  VK_CHECK(vkEnumerateDeviceExtensionProperties(pd, nullptr, &count, nullptr));
  std::vector<VkExtensionProperties> exts(count);
  VK_CHECK(vkEnumerateDeviceExtensionProperties(pd, nullptr, &count, exts.data()));
  for (const auto& e : exts)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

DeviceInfo describe(VkPhysicalDevice pd, uint32_t index) {
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  props.pNext = &driver;
  vkGetPhysicalDeviceProperties2(pd, &props);
  DeviceInfo d;
  d.index = index;
  d.name = props.properties.deviceName;
  d.type = type_name(props.properties.deviceType);
  d.driver = std::string(driver.driverName) + " " + driver.driverInfo;
  d.driver_id = driver.driverID;
  d.api_version = props.properties.apiVersion;
  bool sync2 = d.api_version >= VK_API_VERSION_1_3 ||
               has_device_extension(pd, VK_KHR_SYNCHRONIZATION_2_EXTENSION_NAME);
  bool address = false;
  if (d.api_version >= VK_API_VERSION_1_2) {
    VkPhysicalDeviceBufferDeviceAddressFeatures bda{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_BUFFER_DEVICE_ADDRESS_FEATURES};
    VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
    features.pNext = &bda;
    vkGetPhysicalDeviceFeatures2(pd, &features);
    address = bda.bufferDeviceAddress == VK_TRUE;
  }
  d.usable = d.api_version >= VK_API_VERSION_1_2 && compute_queue_family(pd) >= 0 && sync2 && address;
  return d;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance instance) {
  uint32_t count = 0;
  VK_CHECK(vkEnumeratePhysicalDevices(instance, &count, nullptr));
  std::vector<VkPhysicalDevice> devices(count);
  VK_CHECK(vkEnumeratePhysicalDevices(instance, &count, devices.data()));
  return devices;
}

// Automatic choice: a discrete GPU, else an integrated one, else anything usable
// (lavapipe reports itself as a CPU device).
int choose_device(const std::vector<DeviceInfo>& infos, const std::string& wanted) {
  if (!wanted.empty()) {
    bool numeric = wanted.find_first_not_of("0123456789") == std::string::npos;
    for (const auto& d : infos) {
      bool match = numeric ? d.index == uint32_t(std::stoul(wanted)) : d.name.find(wanted) != std::string::npos;
      if (!match) continue;
      if (!d.usable) throw DeviceError("device '" + d.name + "' lacks Vulkan 1.2, a compute queue, synchronization2 or bufferDeviceAddress");
      return int(d.index);
    }
    throw DeviceError("--device " + wanted + ": no such device (see 'afterglow devices')");
  }
  for (const char* type : {"discrete", "integrated"})
    for (const auto& d : infos)
      if (d.usable && d.type == type) return int(d.index);
  for (const auto& d : infos)
    if (d.usable) return int(d.index);
  throw DeviceError("no usable Vulkan device (needs Vulkan 1.2, a compute queue, synchronization2 and bufferDeviceAddress)");
}

}  // namespace

std::string outdated_driver_warning(VkDriverId driver_id, const std::string& driver_info) {
  if (driver_id != VK_DRIVER_ID_MESA_LLVMPIPE) return "";
  // Lavapipe's driverVersion is a constant 1; its release is in driverInfo, "Mesa 25.0.7-2~bpo12+1 (LLVM ...)".
  const auto at = driver_info.find("Mesa ");
  if (at == std::string::npos) return "";
  const int major = std::atoi(driver_info.c_str() + at + 5);
  if (major <= 0 || major >= 25) return "";
  return "afterglow: warning: lavapipe " + driver_info + " is older than Mesa 25 and about 2x slower; "
         "tools/install-deps.sh installs Mesa 25 from Debian's bookworm-backports";
}

std::vector<DeviceInfo> list_devices() {
  VkInstance instance = create_instance(false, nullptr);
  std::vector<DeviceInfo> infos;
  auto devices = physical_devices(instance);
  for (uint32_t i = 0; i < devices.size(); ++i) infos.push_back(describe(devices[i], i));
  vkDestroyInstance(instance, nullptr);
  return infos;
}

VKAPI_ATTR VkBool32 VKAPI_CALL Context::on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                   VkDebugUtilsMessageTypeFlagsEXT, 
                                                   const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                   void* user) {
  if (severity < VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) return VK_FALSE;
  auto* self = static_cast<Context*>(user);
  self->messages_.fetch_add(1);
  std::fprintf(stderr, "vulkan validation: %s\n", data->pMessage);
  return VK_FALSE;
}

Context::Context(const ContextOptions& options) {
  validation = options.validation;
  for (int k = 0; k < kFaultKinds; ++k) fail_at_[k] = options.fail_at[k];
  VkDebugUtilsMessengerCreateInfoEXT messenger{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  messenger.messageSeverity =
      VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                          VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                          VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messenger.pfnUserCallback = &Context::on_message;
  messenger.pUserData = this;

  // Chained into vkCreateInstance too, so instance creation itself is checked.
  instance = create_instance(validation, &messenger, options.instance_extensions);
  if (validation) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
    VK_CHECK(create(instance, &messenger, nullptr, &messenger_));
  }

  if (options.create_surface) surface = options.create_surface(instance);
  auto devices = physical_devices(instance);
  std::vector<DeviceInfo> infos;
  for (uint32_t i = 0; i < devices.size(); ++i) {
    infos.push_back(describe(devices[i], i));
    if (surface && compute_queue_family(devices[i], surface) < 0) infos.back().usable = false;
  }
  int chosen = choose_device(infos, options.device);
  physical = devices[chosen];
  driver_info = infos[chosen].driver;
  driver_id = infos[chosen].driver_id;
  if (auto warning = outdated_driver_warning(driver_id, driver_info); !warning.empty())
    std::fprintf(stderr, "%s\n", warning.c_str());
  vkGetPhysicalDeviceProperties(physical, &properties);
  vkGetPhysicalDeviceMemoryProperties(physical, &memory);
  queue_family = uint32_t(compute_queue_family(physical, surface));

  uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &family_count, families.data());
  timestamp_period_ns =
      families[queue_family].timestampValidBits > 0 ? properties.limits.timestampPeriod : 0.0f;

  const bool core13 = properties.apiVersion >= VK_API_VERSION_1_3;
  std::vector<const char*> extensions;
  if (!core13) extensions.push_back(VK_KHR_SYNCHRONIZATION_2_EXTENSION_NAME);
  if (surface) extensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
  // The heaps' budgets, for the memory check before the images are allocated.
  memory_budget = has_device_extension(physical, VK_EXT_MEMORY_BUDGET_EXTENSION_NAME);
  if (memory_budget) extensions.push_back(VK_EXT_MEMORY_BUDGET_EXTENSION_NAME);

  VkPhysicalDeviceSynchronization2Features sync2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SYNCHRONIZATION_2_FEATURES};
  sync2.synchronization2 = VK_TRUE;
  // A large scene's buffers are read through their addresses (scene_access.glsl):
  // llvmpipe gathers a load from an address in one masked gather, where a
  // storage buffer's load at a per-lane offset is a loop over the lanes.
  VkPhysicalDeviceBufferDeviceAddressFeatures address{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_BUFFER_DEVICE_ADDRESS_FEATURES};
  address.bufferDeviceAddress = VK_TRUE;
  sync2.pNext = &address;
  float priority = 1.0f;
  VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue_info.queueFamilyIndex = queue_family;
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;
  VkDeviceCreateInfo info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  info.pNext = &sync2;
  info.queueCreateInfoCount = 1;
  info.pQueueCreateInfos = &queue_info;
  info.enabledExtensionCount = uint32_t(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  VK_CHECK(vkCreateDevice(physical, &info, nullptr, &device));
  vkGetDeviceQueue(device, queue_family, 0, &queue);

  auto load = [&](const char* core, const char* khr) {
    PFN_vkVoidFunction f = core13 ? vkGetDeviceProcAddr(device, core) : nullptr;
    if (!f) f = vkGetDeviceProcAddr(device, khr);
    if (!f) throw DeviceError(std::string("the device has no ") + core);
    return f;
  };
  cmd_pipeline_barrier2 =
      reinterpret_cast<PFN_vkCmdPipelineBarrier2>(load("vkCmdPipelineBarrier2", "vkCmdPipelineBarrier2KHR"));
  cmd_write_timestamp2 =
      reinterpret_cast<PFN_vkCmdWriteTimestamp2>(load("vkCmdWriteTimestamp2", "vkCmdWriteTimestamp2KHR"));
  queue_submit2 = reinterpret_cast<PFN_vkQueueSubmit2>(load("vkQueueSubmit2", "vkQueueSubmit2KHR"));
  pipeline_cache = open_pipeline_cache(*this, options.cache_dir);
}

Context::~Context() {
  if (abandoned) return;
  if (device) {
    vkDeviceWaitIdle(device);
    close_pipeline_cache(*this, pipeline_cache);
    vkDestroyDevice(device, nullptr);
  }
  if (surface) vkDestroySurfaceKHR(instance, surface, nullptr);
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
    destroy(instance, messenger_, nullptr);
  }
  if (instance) vkDestroyInstance(instance, nullptr);
}

bool Context::inject(Fault f) const {
  const int k = int(f);
  return ++calls_[k] == fail_at_[k];
}

uint32_t Context::find_memory_type(uint32_t type_bits, VkMemoryPropertyFlags wanted) const {
  for (uint32_t i = 0; i < memory.memoryTypeCount; ++i)
    if ((type_bits & (1u << i)) && (memory.memoryTypes[i].propertyFlags & wanted) == wanted) return i;
  throw VulkanError("no memory type with the wanted properties");
}

}  // namespace ag::vk
