#include "vk/pipeline.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "util/error.h"
#include "vk/check.h"
#include "vk/context.h"

namespace ag::vk {

std::string shader_dir() {
  if (const char* env = std::getenv("AFTERGLOW_SHADER_DIR")) return env;
  std::error_code ec;
  auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "shaders";
  auto dir = exe.parent_path();
  for (auto candidate : {dir / "shaders", dir.parent_path() / "shaders"})
    if (std::filesystem::exists(candidate / "raytrace.comp.spv")) return candidate.string();
  return (dir / "shaders").string();
}

std::vector<uint32_t> load_spirv(const std::string& name) {
  std::string path = shader_dir() + "/" + name;
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw VulkanError("cannot open shader " + path + " (was the project built?)");
  auto size = size_t(in.tellg());
  if (size == 0 || size % 4) throw VulkanError("shader " + path + " is not SPIR-V");
  std::vector<uint32_t> code(size / 4);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(code.data()), std::streamsize(size));
  return code;
}

ComputePipeline create_compute_pipeline(const Context& ctx, const std::string& spirv_name,
                                        const std::vector<VkDescriptorType>& bindings,
                                        const std::vector<SpecConstant>& spec, VkPipelineCache cache,
                                        uint32_t push_constant_bytes) {
  ComputePipeline p;
  std::vector<VkDescriptorSetLayoutBinding> layout_bindings;
  for (uint32_t i = 0; i < bindings.size(); ++i)
    if (bindings[i] != kNoBinding) layout_bindings.push_back({i, bindings[i], 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr});
  VkDescriptorSetLayoutCreateInfo set_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  set_info.bindingCount = uint32_t(layout_bindings.size());
  set_info.pBindings = layout_bindings.data();
  VK_CHECK(vkCreateDescriptorSetLayout(ctx.device, &set_info, nullptr, &p.set_layout));

  VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout_info.setLayoutCount = 1;
  layout_info.pSetLayouts = &p.set_layout;
  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_constant_bytes};
  layout_info.pushConstantRangeCount = push_constant_bytes ? 1 : 0;
  layout_info.pPushConstantRanges = &range;
  VK_CHECK(vkCreatePipelineLayout(ctx.device, &layout_info, nullptr, &p.layout));

  auto code = load_spirv(spirv_name);
  VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  module_info.codeSize = code.size() * 4;
  module_info.pCode = code.data();
  VkShaderModule module = VK_NULL_HANDLE;
  VK_CHECK(vkCreateShaderModule(ctx.device, &module_info, nullptr, &module));

  std::vector<VkSpecializationMapEntry> entries;
  std::vector<uint32_t> values;
  for (uint32_t i = 0; i < spec.size(); ++i) {
    entries.push_back({spec[i].id, uint32_t(i * sizeof(uint32_t)), sizeof(uint32_t)});
    values.push_back(spec[i].value);
  }
  VkSpecializationInfo spec_info{uint32_t(entries.size()), entries.data(), values.size() * sizeof(uint32_t),
                                 values.data()};

  VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  info.stage.module = module;
  info.stage.pName = "main";
  info.stage.pSpecializationInfo = spec.empty() ? nullptr : &spec_info;
  info.layout = p.layout;
  VkResult r = vkCreateComputePipelines(ctx.device, cache ? cache : ctx.pipeline_cache.cache, 1, &info, nullptr,
                                        &p.pipeline);
  vkDestroyShaderModule(ctx.device, module, nullptr);
  VK_CHECK(r);
  return p;
}

void destroy(const Context& ctx, ComputePipeline& p) {
  if (p.pipeline) vkDestroyPipeline(ctx.device, p.pipeline, nullptr);
  if (p.layout) vkDestroyPipelineLayout(ctx.device, p.layout, nullptr);
  if (p.set_layout) vkDestroyDescriptorSetLayout(ctx.device, p.set_layout, nullptr);
  p = ComputePipeline{};
}

void dispatch_2d(VkCommandBuffer cmd, const ComputePipeline& p, VkDescriptorSet set, uint32_t width,
                 uint32_t height, uint32_t tile_x, uint32_t tile_y) {
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, p.pipeline);
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, p.layout, 0, 1, &set, 0, nullptr);
  vkCmdDispatch(cmd, (width + tile_x - 1) / tile_x, (height + tile_y - 1) / tile_y, 1);
}

void dispatch_indirect(VkCommandBuffer cmd, const ComputePipeline& p, VkDescriptorSet set, VkBuffer args,
                       VkDeviceSize offset) {
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, p.pipeline);
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, p.layout, 0, 1, &set, 0, nullptr);
  vkCmdDispatchIndirect(cmd, args, offset);
}

std::vector<VkDescriptorSet> allocate_sets(const Context& ctx, VkDescriptorPool pool, VkDescriptorSetLayout layout,
                                           uint32_t count) {
  std::vector<VkDescriptorSet> sets(count);
  std::vector<VkDescriptorSetLayout> layouts(count, layout);
  VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  alloc.descriptorPool = pool;
  alloc.descriptorSetCount = count;
  alloc.pSetLayouts = layouts.data();
  VK_CHECK(vkAllocateDescriptorSets(ctx.device, &alloc, sets.data()));
  return sets;
}

void write_descriptors(const Context& ctx, VkDescriptorSet set, const std::vector<DescriptorWrite>& writes) {
  std::vector<VkDescriptorBufferInfo> buffers(writes.size());
  std::vector<VkDescriptorImageInfo> images(writes.size());
  std::vector<VkWriteDescriptorSet> w(writes.size());
  for (size_t i = 0; i < writes.size(); ++i) {
    w[i] = VkWriteDescriptorSet{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w[i].dstSet = set;
    w[i].dstBinding = writes[i].binding;
    w[i].descriptorCount = 1;
    w[i].descriptorType = writes[i].type;
    if (writes[i].type == VK_DESCRIPTOR_TYPE_STORAGE_IMAGE) {
      images[i] = {VK_NULL_HANDLE, writes[i].view, VK_IMAGE_LAYOUT_GENERAL};
      w[i].pImageInfo = &images[i];
    } else {
      buffers[i] = {writes[i].buffer, 0, VK_WHOLE_SIZE};
      w[i].pBufferInfo = &buffers[i];
    }
  }
  vkUpdateDescriptorSets(ctx.device, uint32_t(w.size()), w.data(), 0, nullptr);
}

}  // namespace ag::vk
