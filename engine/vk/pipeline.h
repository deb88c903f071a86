// pipeline.h: SPIR-V loading (relative to the executable), compute pipelines
// with specialisation constants, and descriptor-set plumbing.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ag::vk {

class Context;

// The folder with the compiled shaders: $AFTERGLOW_SHADER_DIR, else
// <executable dir>/shaders, else <executable dir>/../shaders.
std::string shader_dir();
std::vector<uint32_t> load_spirv(const std::string& name);  // e.g. "raytrace.comp.spv"

struct SpecConstant {
  uint32_t id;
  uint32_t value;  // every constant is a 32-bit uint or bool in our shaders
};

struct ComputePipeline {
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkPipeline pipeline = VK_NULL_HANDLE;
};

// A gap in a binding list: no descriptor at that number.
inline constexpr VkDescriptorType kNoBinding = VK_DESCRIPTOR_TYPE_MAX_ENUM;

// bindings: descriptor types in binding order 0..n-1 (kNoBinding: none), all visible to compute.
// cache: VK_NULL_HANDLE = the context's on-disk pipeline cache.
// push_constant_bytes: the size of a compute push-constant block, 0 for none.
ComputePipeline create_compute_pipeline(const Context& ctx, const std::string& spirv_name,
                                        const std::vector<VkDescriptorType>& bindings,
                                        const std::vector<SpecConstant>& spec,
                                        VkPipelineCache cache = VK_NULL_HANDLE, uint32_t push_constant_bytes = 0);
void destroy(const Context& ctx, ComputePipeline& p);

// One write of a descriptor set: a buffer or a storage image (GENERAL layout).
struct DescriptorWrite {
  uint32_t binding;
  VkDescriptorType type;
  VkBuffer buffer = VK_NULL_HANDLE;  // for buffer types (whole range)
  VkImageView view = VK_NULL_HANDLE; // for storage images
};

// Binds the pipeline and its one set, and dispatches enough tiles of
// tile_x * tile_y invocations to cover width x height (rounded up: the shaders
// guard the image bounds).
void dispatch_2d(VkCommandBuffer cmd, const ComputePipeline& p, VkDescriptorSet set, uint32_t width,
                 uint32_t height, uint32_t tile_x, uint32_t tile_y);
// Binds the pipeline and its one set, and dispatches the group counts the
// device wrote at offset of args (VkDispatchIndirectCommand).
void dispatch_indirect(VkCommandBuffer cmd, const ComputePipeline& p, VkDescriptorSet set, VkBuffer args,
                       VkDeviceSize offset);

// count sets of one layout from the pool (freed with the pool).
std::vector<VkDescriptorSet> allocate_sets(const Context& ctx, VkDescriptorPool pool, VkDescriptorSetLayout layout,
                                           uint32_t count);

void write_descriptors(const Context& ctx, VkDescriptorSet set, const std::vector<DescriptorWrite>& writes);

}  // namespace ag::vk
