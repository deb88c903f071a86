#include "vk/timer.h"

#include "vk/check.h"
#include "vk/context.h"

namespace ag::vk {

StageTimer create_stage_timer(const Context& ctx, uint32_t stages) {
  StageTimer t;
  t.stages = stages;
  if (ctx.timestamp_period_ns <= 0.0f) return t;
  VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  info.queryType = VK_QUERY_TYPE_TIMESTAMP;
  info.queryCount = 2 * stages;
  VK_CHECK(vkCreateQueryPool(ctx.device, &info, nullptr, &t.pool));
  return t;
}

void destroy(const Context& ctx, StageTimer& t) {
  if (t.pool) vkDestroyQueryPool(ctx.device, t.pool, nullptr);
  t = StageTimer{};
}

void reset(const Context&, VkCommandBuffer cmd, const StageTimer& t) {
  if (t.pool) vkCmdResetQueryPool(cmd, t.pool, 0, 2 * t.stages);
}

// Both stamps use the compute stage: a stamp is written once every earlier
// command has finished that stage, so a stage's begin is the end of the work
// before it (a TOP_OF_PIPE begin could be written while that work still runs).
void begin_stage(const Context& ctx, VkCommandBuffer cmd, const StageTimer& t, uint32_t stage) {
  if (t.pool) ctx.cmd_write_timestamp2(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, t.pool, 2 * stage);
}

void end_stage(const Context& ctx, VkCommandBuffer cmd, const StageTimer& t, uint32_t stage) {
  if (t.pool) ctx.cmd_write_timestamp2(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, t.pool, 2 * stage + 1);
}

std::vector<double> read_ms(const Context& ctx, const StageTimer& t, const std::vector<bool>& recorded) {
  std::vector<double> ms(t.stages, -1.0);
  if (!t.pool) return ms;
  for (uint32_t s = 0; s < t.stages; ++s) {
    if (s >= recorded.size() || !recorded[s]) continue;
    uint64_t stamps[2] = {0, 0};
    VK_CHECK(vkGetQueryPoolResults(ctx.device, t.pool, 2 * s, 2, sizeof(stamps), stamps, sizeof(uint64_t),
                                   VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
    ms[s] = double(stamps[1] - stamps[0]) * ctx.timestamp_period_ns * 1e-6;
  }
  return ms;
}

}  // namespace ag::vk
