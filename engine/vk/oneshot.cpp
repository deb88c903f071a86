#include "vk/oneshot.h"

#include <algorithm>
#include <chrono>

#include "vk/check.h"
#include "vk/context.h"
#include "vk/resources.h"

namespace ag::vk {

double run_once(const Context& ctx, const ComputePipeline& p, const std::vector<VkBuffer>& storage_buffers,
                uint32_t groups_x, const void* push, uint32_t push_bytes) {
  VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, uint32_t(std::max<size_t>(1, storage_buffers.size()))};
  VkDescriptorPoolCreateInfo pi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  pi.maxSets = 1;
  pi.poolSizeCount = 1;
  pi.pPoolSizes = &size;
  VkDescriptorPool pool;
  VK_CHECK(vkCreateDescriptorPool(ctx.device, &pi, nullptr, &pool));
  VkDescriptorSet set = allocate_sets(ctx, pool, p.set_layout, 1)[0];
  std::vector<DescriptorWrite> writes;
  for (uint32_t i = 0; i < storage_buffers.size(); ++i)
    writes.push_back({i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, storage_buffers[i]});
  write_descriptors(ctx, set, writes);

  VkCommandPoolCreateInfo ci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  ci.queueFamilyIndex = ctx.queue_family;
  VkCommandPool cmd_pool;
  VK_CHECK(vkCreateCommandPool(ctx.device, &ci, nullptr, &cmd_pool));
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = cmd_pool;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cmd;
  VK_CHECK(vkAllocateCommandBuffers(ctx.device, &ai, &cmd));
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  VK_CHECK(vkBeginCommandBuffer(cmd, &bi));
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, p.pipeline);
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, p.layout, 0, 1, &set, 0, nullptr);
  if (push_bytes) vkCmdPushConstants(cmd, p.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push);
  vkCmdDispatch(cmd, groups_x, 1, 1);
  // The host reads the results after the fence.
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  b.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
  b.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &b, 0, nullptr,
                       0, nullptr);
  VK_CHECK(vkEndCommandBuffer(cmd));
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  VkFence fence;
  VK_CHECK(vkCreateFence(ctx.device, &fi, nullptr, &fence));
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  auto t0 = std::chrono::steady_clock::now();
  VK_CHECK(vkQueueSubmit(ctx.queue, 1, &si, fence));
  VK_CHECK(vkWaitForFences(ctx.device, 1, &fence, VK_TRUE, UINT64_MAX));
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  vkDestroyFence(ctx.device, fence, nullptr);
  vkDestroyCommandPool(ctx.device, cmd_pool, nullptr);
  vkDestroyDescriptorPool(ctx.device, pool, nullptr);
  return secs;
}

double measure_fma_rate(const Context& ctx, int runs) {
  // fma_ceiling.comp: kFmaChains independent vec4 chains per invocation, so
  // the FMA units never wait on a result (latency 4 cycles, 2 units a core).
  constexpr uint32_t kGroups = 2048, kGroupSize = 64, kIterations = 4096, kFmasPerIteration = 8 * 4;
  Buffer out = create_host_buffer(ctx, VkDeviceSize(kGroups) * kGroupSize * sizeof(float),
                                  VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
  ComputePipeline p = create_compute_pipeline(ctx, "fma_ceiling.comp.spv", {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}, {},
                                              VK_NULL_HANDLE, sizeof(uint32_t));
  const uint32_t iterations = kIterations;
  run_once(ctx, p, {out.buffer}, kGroups / 8, &iterations, sizeof(iterations));  // compile and first touch
  double best = 1e30;
  for (int r = 0; r < runs; ++r) best = std::min(best, run_once(ctx, p, {out.buffer}, kGroups, &iterations, 4));
  destroy(ctx, p);
  destroy(ctx, out);
  return double(kGroups) * kGroupSize * kIterations * kFmasPerIteration / best;
}

}  // namespace ag::vk
