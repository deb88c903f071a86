#include "vk/pipeline_cache.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "io/atomic_file.h"
#include "vk/check.h"
#include "vk/context.h"

namespace ag::vk {

std::string default_cache_dir() {
  if (const char* d = std::getenv("AFTERGLOW_CACHE_DIR")) return d;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/afterglow";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/afterglow";
  return ".afterglow-cache";
}

namespace {

std::string uuid_hex(const uint8_t* uuid) {
  char b[2 * VK_UUID_SIZE + 1];
  for (uint32_t i = 0; i < VK_UUID_SIZE; ++i) std::snprintf(b + 2 * i, 3, "%02x", uuid[i]);
  return b;
}

// The header every pipeline cache starts with (Vulkan spec,
// VkPipelineCacheHeaderVersionOne): check it is this device's before handing
// the data to the driver.
std::string header_problem(const std::vector<char>& data, const VkPhysicalDeviceProperties& props) {
  VkPipelineCacheHeaderVersionOne h;
  if (data.size() < sizeof(h)) return "too short for a pipeline cache header";
  std::memcpy(&h, data.data(), sizeof(h));
  if (h.headerSize < sizeof(h) || h.headerSize > data.size()) return "bad header size";
  if (h.headerVersion != VK_PIPELINE_CACHE_HEADER_VERSION_ONE) return "unknown header version";
  if (h.vendorID != props.vendorID || h.deviceID != props.deviceID) return "made by another device";
  if (std::memcmp(h.pipelineCacheUUID, props.pipelineCacheUUID, VK_UUID_SIZE) != 0)
    return "made by another driver version";
  return "";
}

}  // namespace

PipelineCache open_pipeline_cache(const Context& ctx, const std::string& dir) {
  PipelineCache pc;
  std::vector<char> data;
  if (dir != "none") {
    std::string folder = dir.empty() ? default_cache_dir() : dir;
    pc.path = folder + "/pipelines-" + uuid_hex(ctx.properties.pipelineCacheUUID) + ".bin";
    std::ifstream in(pc.path, std::ios::binary);
    if (in) {
      data.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      std::string problem = header_problem(data, ctx.properties);
      if (!problem.empty()) {
        std::fprintf(stderr, "afterglow: warning: ignoring pipeline cache %s: %s\n", pc.path.c_str(), problem.c_str());
        data.clear();
      }
    }
  }
  VkPipelineCacheCreateInfo info{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  info.initialDataSize = data.size();
  info.pInitialData = data.empty() ? nullptr : data.data();
  VkResult r = vkCreatePipelineCache(ctx.device, &info, nullptr, &pc.cache);
  if (r != VK_SUCCESS && !data.empty()) {
    // The driver refused the data after all: start empty.
    std::fprintf(stderr, "afterglow: warning: ignoring pipeline cache %s: %s\n", pc.path.c_str(), result_name(r));
    info.initialDataSize = 0;
    info.pInitialData = nullptr;
    data.clear();
    r = vkCreatePipelineCache(ctx.device, &info, nullptr, &pc.cache);
  }
  VK_CHECK(r);
  pc.loaded = !data.empty();
  pc.loaded_bytes = data.size();
  return pc;
}

void close_pipeline_cache(const Context& ctx, PipelineCache& pc) {
  if (!pc.cache) return;
  if (!pc.path.empty()) {
    size_t size = 0;
    if (vkGetPipelineCacheData(ctx.device, pc.cache, &size, nullptr) == VK_SUCCESS && size > 0) {
      std::vector<char> data(size);
      if (vkGetPipelineCacheData(ctx.device, pc.cache, &size, data.data()) == VK_SUCCESS) {
        try {
          io::write_atomically(pc.path, [&](const std::string& temp) {
            std::ofstream out(temp, std::ios::binary);
            out.write(data.data(), std::streamsize(size));
            if (!out) throw std::runtime_error("write failed");
          });
        } catch (const std::exception& e) {
          // A cache that cannot be saved costs the next start-up time, nothing else.
          std::fprintf(stderr, "afterglow: warning: cannot save pipeline cache %s: %s\n", pc.path.c_str(), e.what());
        }
      }
    }
  }
  vkDestroyPipelineCache(ctx.device, pc.cache, nullptr);
  pc = PipelineCache{};
}

}  // namespace ag::vk
