// pipeline_cache.h: a VkPipelineCache kept on disk per device, so start-up
// does not repeat the shader compile between runs. The file is named by the
// device's pipelineCacheUUID; a corrupt or foreign file is ignored with a
// warning (its header is checked before the driver sees it) and replaced.
#pragma once

#include <vulkan/vulkan.h>

#include <string>

namespace ag::vk {

class Context;

// The folder: $AFTERGLOW_CACHE_DIR, else $XDG_CACHE_HOME/afterglow, else
// ~/.cache/afterglow.
std::string default_cache_dir();

struct PipelineCache {
  VkPipelineCache cache = VK_NULL_HANDLE;
  std::string path;         // "" when caching is off
  bool loaded = false;      // started from a valid file
  size_t loaded_bytes = 0;
};

// dir "" = the default folder; "none" = no file (an in-memory cache only).
PipelineCache open_pipeline_cache(const Context& ctx, const std::string& dir);
// Writes the cache back (atomically) and destroys it.
void close_pipeline_cache(const Context& ctx, PipelineCache& pc);

}  // namespace ag::vk
