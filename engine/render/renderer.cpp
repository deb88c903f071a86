#include "render/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>
#include <string>

#include "camera/camera_path.h"
#include "shared.h"
#include "util/error.h"
#include "util/hash.h"
#include "vk/barrier.h"
#include "vk/check.h"
#include "vk/context.h"
#include "vk/memory_budget.h"

namespace ag {
namespace {

constexpr VkImageLayout kGeneral = VK_IMAGE_LAYOUT_GENERAL;
constexpr VkImageLayout kCopySrc = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
constexpr auto kCompute = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
constexpr auto kCopy = VK_PIPELINE_STAGE_2_COPY_BIT;
constexpr auto kTransfer = VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT;  // vkCmdUpdateBuffer
constexpr auto kIndirect = VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT;  // vkCmdDispatchIndirect's arguments
constexpr auto kIndirectRead = VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT;
constexpr auto kRead = VK_ACCESS_2_SHADER_STORAGE_READ_BIT;
constexpr auto kWrite = VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT;
constexpr auto kCopyRead = VK_ACCESS_2_TRANSFER_READ_BIT;

void copy_image_to_buffer(VkCommandBuffer cmd, const vk::Image& img, const vk::Buffer& buf) {
  VkBufferImageCopy region{};
  region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.imageExtent = {img.width, img.height, 1};
  vkCmdCopyImageToBuffer(cmd, img.image, kCopySrc, buf.buffer, 1, &region);
}

// Earlier reads (shaders, copies) of img finish before a shader writes it
// (write after read), and earlier writes are ordered before it too (write after
// write: an image written on two frames with no read between them).
vk::ImageBarrier before_write(const vk::Image& img) {
  return {img.image, kCompute | kCopy, kRead | kWrite | kCopyRead, kCompute, kWrite, kGeneral, kGeneral};
}
// A read-after-write hazard: a shader's writes are visible to a later shader.
vk::ImageBarrier before_read(const vk::Image& img) {
  return {img.image, kCompute, kWrite, kCompute, kRead, kGeneral, kGeneral};
}

}  // namespace

double watchdog_limit_s(const RenderSettings& s, double longest_frame_s, bool any_finished) {
  if (s.watchdog_s > 0) return s.watchdog_s;
  if (!any_finished) return std::max(300.0, 1e-6 * double(s.width) * s.height * s.spp);
  return std::max(10.0, 20.0 * longest_frame_s);
}

glm::vec2 frame_jitter(uint32_t seed, uint32_t frame) {
  // Halton (2, 3), rotated per seed (Cranley-Patterson) so seeds differ.
  auto radical_inverse = [](uint32_t i, uint32_t base) {
    double f = 1.0, r = 0.0;
    for (; i > 0; i /= base) {
      f /= base;
      r += f * (i % base);
    }
    return r;
  };
  const uint32_t h = pcg_hash(seed);
  double rx = (h & 0xffffu) / 65536.0, ry = (h >> 16) / 65536.0;
  double x = radical_inverse(frame + 1, 2) + rx, y = radical_inverse(frame + 1, 3) + ry;
  return glm::vec2(float(x - std::floor(x)), float(y - std::floor(y)));
}

Renderer::Renderer(vk::Context& ctx, const Scene& scene, const RenderSettings& settings)
    : ctx_(ctx), scene_(scene), settings_(settings), mode_(settings.accumulate) {
  try {
    create();
    denoise_on_ = denoise_.passes > 0;
  } catch (...) {
    // Refused or out of memory half-way: what exists goes before the context does.
    release();
    throw;
  }
}

void Renderer::create() {
  vk::Context& ctx = ctx_;
  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool_info.queueFamilyIndex = ctx.queue_family;
  VK_CHECK(vkCreateCommandPool(ctx.device, &pool_info, nullptr, &command_pool_));

  // Sized for every stage's sets in every slot and parity, with room: a slot
  // has 11 sets (raytrace 1, accumulate 2, extra 2, denoise 2, tonemap 4)
  // holding 16 uniform buffers, 56 storage images and 17 storage buffers (a
  // large scene's buffers and the denoise stage's are read through their
  // addresses, with no descriptor).
  VkDescriptorPoolSize sizes[] = {
      {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 24 * kFrameSlots},
      {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 64 * kFrameSlots},
      {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 40 * kFrameSlots},
  };
  VkDescriptorPoolCreateInfo dp{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dp.maxSets = 16 * kFrameSlots;
  dp.poolSizeCount = 3;
  dp.pPoolSizes = sizes;
  VK_CHECK(vkCreateDescriptorPool(ctx.device, &dp, nullptr, &descriptor_pool_));

  for (auto& slot : slots_) {
    VkCommandBufferAllocateInfo cb{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cb.commandPool = command_pool_;
    cb.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    cb.commandBufferCount = 1;
    VK_CHECK(vkAllocateCommandBuffers(ctx.device, &cb, &slot.cmd));
    VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VK_CHECK(vkCreateFence(ctx.device, &fi, nullptr, &slot.fence));
    slot.uniforms =
        vk::create_host_buffer(ctx, sizeof(gpu::FrameUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, "the frame uniforms");
    slot.timer = vk::create_stage_timer(ctx, kStageCount);
  }
  create_size_dependent();
}

void Renderer::create_size_dependent() {
  // Resources follow the mode the renderer was made with, so it can switch.
  const ResourcePlan plan = plan_resources(settings_, traces_chain(scene_, settings_));

  // The pipelines first, while memory is free: a driver whose compiler runs out
  // of memory may crash rather than fail (lavapipe does).
  raytrace_ = create_raytrace_stage(ctx_, scene_, settings_);
  if (plan.accumulate)
    accumulate_ = create_accumulate_stage(ctx_, {settings_.accumulate, plan.debug, plan.chain, plan.colour_tests, plan.extra,
                                                 raytrace_.scene.large, plan.denoise});
  if (plan.extra) extra_ = create_extra_stage(ctx_, raytrace_);
  if (plan.denoise) denoise_ = create_denoise_stage(ctx_, settings_);
  if (settings_.tonemap) tonemap_ = create_tonemap_stage(ctx_);

  // Then the images and buffers of this size (checked against memory first).
  const std::string mode = std::string("accumulate ") +
                           (!plan.accumulate ? "none"
                            : settings_.accumulate == gpu::kAccumReproject ? "reproject" : "plain") +
                           (plan.denoise ? ", denoise svgf" : "");
  create_frame_resources(ctx_, res_, settings_.width, settings_.height, plan, mode);

  std::vector<VkBuffer> uniform_buffers;
  for (auto& slot : slots_) uniform_buffers.push_back(slot.uniforms.buffer);
  // Without accumulation there is one copy of the raytrace outputs (parity
  // stays 0): the sets of copy 1, never bound, name copy 0.
  const int second = plan.accumulate ? 1 : 0;
  write_raytrace_sets(ctx_, raytrace_, descriptor_pool_, uniform_buffers,
                      {{&res_.raw[0], &res_.raw[second]},
                       {&res_.target[0], &res_.target[second]},
                       {&res_.chain[0], &res_.chain[second]},
                       &res_.denoise.guide});
  if (plan.accumulate)
    write_accumulate_sets(ctx_, accumulate_, descriptor_pool_, uniform_buffers,
                          {{&res_.raw[0], &res_.raw[1]}, &res_.history, &res_.mask, &res_.debug_colour,
                           &res_.debug_distance, &res_.debug_position, &raytrace_.scene,
                           {&res_.target[0], &res_.target[1]}, {&res_.chain[0], &res_.chain[1]}, &res_.extra_list,
                           &res_.denoise.guide, &res_.ldr});
  if (plan.extra)
    write_extra_sets(ctx_, extra_, descriptor_pool_, uniform_buffers, raytrace_, res_.extra_list, res_.history,
                     res_.mask, res_.ldr);
  if (plan.denoise) write_denoise_sets(ctx_, denoise_, descriptor_pool_, uniform_buffers, res_.history, res_.ldr);
  if (settings_.tonemap) {
    // Parity p writes history[1 - p]; without accumulation the raw colour.
    const bool acc = plan.accumulate;
    TonemapInputs inputs = {{acc ? &res_.history.colour[1] : &res_.target[0], acc ? &res_.history.colour[0] : &res_.target[0]},
                            {&res_.raw[0], &res_.raw[second]}, &res_.denoise.denoised};
    write_tonemap_sets(ctx_, tonemap_, descriptor_pool_, uniform_buffers, inputs, res_.ldr);
  }

  // Every image moves from UNDEFINED to GENERAL once, here; the compute stages
  // use GENERAL, and read-back copies go to TRANSFER_SRC_OPTIMAL and back.
  // Never returning to UNDEFINED keeps the history from being discarded.
  VkCommandBuffer cmd = slots_[0].cmd;
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(cmd, &begin));
  std::vector<vk::ImageBarrier> init;
  for (const vk::Image* img : res_.images)
    init.push_back({img->image, VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE, kCompute, kRead | kWrite,
                    VK_IMAGE_LAYOUT_UNDEFINED, kGeneral});
  vk::image_barriers(ctx_, cmd, init.data(), uint32_t(init.size()));
  VK_CHECK(vkEndCommandBuffer(cmd));
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &cmd;
  VK_CHECK(vkQueueSubmit(ctx_.queue, 1, &submit, slots_[0].fence));
  VK_CHECK(vkWaitForFences(ctx_.device, 1, &slots_[0].fence, VK_TRUE, UINT64_MAX));
  VK_CHECK(vkResetFences(ctx_.device, 1, &slots_[0].fence));
  history_valid_ = false;
  // Frame times of the old size say nothing of the new one.
  longest_frame_s_ = 0.0;
  any_finished_ = false;
}

void Renderer::destroy_size_dependent() {
  destroy(ctx_, extra_);
  destroy(ctx_, tonemap_);
  destroy(ctx_, accumulate_);
  destroy(ctx_, denoise_);
  destroy(ctx_, raytrace_);
  destroy_frame_resources(ctx_, res_);
  if (descriptor_pool_) vkResetDescriptorPool(ctx_.device, descriptor_pool_, 0);
}

Renderer::~Renderer() { release(); }

void Renderer::release() {
  // A hung frame's work may still run: waiting would hang as well, and
  // destroying what it uses is undefined. The process exits without either.
  if (hung_) return;
  // Nothing is destroyed while a submitted frame may still use it (after a
  // lost device the wait fails at once; what remains is destroyed all the same).
  vkDeviceWaitIdle(ctx_.device);
  destroy_size_dependent();
  for (auto& slot : slots_) {
    vk::destroy(ctx_, slot.timer);
    vk::destroy(ctx_, slot.uniforms);
    if (slot.fence) vkDestroyFence(ctx_.device, slot.fence, nullptr);
    slot.fence = VK_NULL_HANDLE;
  }
  if (descriptor_pool_) vkDestroyDescriptorPool(ctx_.device, descriptor_pool_, nullptr);
  if (command_pool_) vkDestroyCommandPool(ctx_.device, command_pool_, nullptr);
  descriptor_pool_ = VK_NULL_HANDLE;
  command_pool_ = VK_NULL_HANDLE;
}

void Renderer::resize(uint32_t width, uint32_t height) {
  finish();
  VK_CHECK(vkDeviceWaitIdle(ctx_.device));
  destroy_size_dependent();
  settings_.width = width;
  settings_.height = height;
  create_size_dependent();
  previous_pose_.reset();
  previous_frame_.reset();
}

void Renderer::set_accumulate(uint32_t mode) {
  mode = std::min(mode, settings_.accumulate);
  if (mode_ == 0 && mode != 0) history_valid_ = false;
  mode_ = mode;
}

void Renderer::set_spp(uint32_t spp) {
  if (spp == settings_.spp || spp == 0) return;
  settings_.spp = spp;
  resize(settings_.width, settings_.height);
}

void Renderer::record_frame(Slot& slot, uint32_t slot_index, const FrameRecipe& recipe) {
  VkCommandBuffer cmd = slot.cmd;
  const uint32_t w = settings_.width, h = settings_.height;
  const bool acc = accumulating();
  // Parity p reads history p and writes history 1 - p; raytrace writes its
  // outputs' copy p, and accumulate reads copy 1 - p as what the history's pixels showed.
  const uint32_t p = parity_;
  const HistoryImages& hist = res_.history;
  const vk::Image& hist_out = hist.colour[1 - p];
  // The denoise stage's last pass writes the displayed image itself.
  const bool fused_tonemap = acc && recipe.denoise && denoise_.tonemap;
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(cmd, &begin));
  vk::reset(ctx_, cmd, slot.timer);
  slot.recorded = {};

  // Raytrace overwrites its outputs' copy p, which the frame before the
  // previous one wrote and the previous frame's accumulate read (as the
  // history's), or, without accumulation, the previous frame read.
  vk::ImageBarrier before_raytrace[] = {before_write(res_.target[p]), before_write(res_.chain[p])};
  vk::image_barriers(ctx_, cmd, before_raytrace, 2);
  // The raw colour and guide buffers, likewise (read by the previous frame's
  // accumulate, denoise, tonemap or copy): a memory barrier, as buffers carry no layout.
  vk::memory_barrier(ctx_, cmd, kCompute | kCopy, kRead | kWrite | kCopyRead, kCompute, kWrite);
  vk::begin_stage(ctx_, cmd, slot.timer, kStageRaytrace);
  record_raytrace(ctx_, cmd, raytrace_, slot_index, p, trace_grid(trace_divisor(), w, h), trace_divisor());
  vk::end_stage(ctx_, cmd, slot.timer, kStageRaytrace);
  slot.recorded[kStageRaytrace] = true;
  // Counting rays: this frame's atomic adds are visible to the host after its
  // fence, and ordered after the previous frame's (the next frame's raytrace
  // waits on this barrier's compute stage as well).
  if (settings_.count_rays)
    vk::memory_barrier(ctx_, cmd, kCompute, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       kCompute | VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_HOST_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);

  // Accumulate, or tonemap without it, reads the raw colour (and the guide) raytrace wrote.
  vk::memory_barrier(ctx_, cmd, kCompute, kWrite, kCompute, kRead);
  if (acc) {
    // Accumulate reads this frame's colour, distance and chain, the previous
    // frame's (what the history's pixels showed) and the history the previous
    // frame's accumulate wrote; it overwrites the other history set, the mask
    // and the debug images, which earlier frames read, and with the fused
    // tonemap the rgba8 image, which the previous frame's copy or presentation read.
    vk::ImageBarrier before_accumulate[] = {
        before_read(res_.target[p]),      before_read(res_.chain[p]),
        before_read(res_.target[1 - p]),  before_read(res_.chain[1 - p]),
        before_read(hist.colour[p]),      before_read(hist.fast[p]),
        before_read(hist.features[p]),    before_write(hist_out),
        before_write(hist.fast[1 - p]),   before_write(hist.features[1 - p]),
        before_write(res_.mask),          before_write(res_.debug_colour),
        before_write(res_.debug_distance), before_write(res_.debug_position),
        before_write(res_.ldr),
    };
    vk::image_barriers(ctx_, cmd, before_accumulate, recipe.display_in_accumulate ? 15 : 14);
    if (recipe.extra) {
      // The extra-sample list starts empty: the previous frame's extra stage
      // has read it (as its dispatch's arguments and in the shader) before it
      // is reset, and accumulate appends to it after.
      vk::memory_barrier(ctx_, cmd, kCompute | kIndirect, kRead | kIndirectRead, kTransfer,
                         VK_ACCESS_2_TRANSFER_WRITE_BIT);
      const gpu::ExtraListHeader empty{0, 1, 1, 0, 0, 0, 0, 0};
      vkCmdUpdateBuffer(cmd, res_.extra_list.buffer, 0, sizeof(empty), &empty);
      vk::memory_barrier(ctx_, cmd, kTransfer, VK_ACCESS_2_TRANSFER_WRITE_BIT, kCompute, kRead | kWrite);
    }
    vk::begin_stage(ctx_, cmd, slot.timer, kStageAccumulate);
    const AccumulateOutputs outputs =
        recipe.dump ? kAccumWithDebug : recipe.readback ? kAccumWithMask : kAccumHistoryOnly;
    record_accumulate(cmd, accumulate_, slot_index, p, recipe.still, outputs, w, h);
    vk::end_stage(ctx_, cmd, slot.timer, kStageAccumulate);
    slot.recorded[kStageAccumulate] = true;

    if (recipe.extra) {
      // The extra stage reads the list accumulate wrote (the header as its
      // dispatch's arguments) and reads and writes the history and mask
      // accumulate wrote (and with the fused tonemap rewrites rgba8 pixels):
      // one memory barrier covers them all (no layout changes).
      vk::memory_barrier(ctx_, cmd, kCompute, kWrite, kCompute | kIndirect, kRead | kWrite | kIndirectRead);
      vk::begin_stage(ctx_, cmd, slot.timer, kStageExtra);
      record_extra(cmd, extra_, slot_index, p, res_.extra_list, recipe.readback);
      vk::end_stage(ctx_, cmd, slot.timer, kStageExtra);
      slot.recorded[kStageExtra] = true;
    }

    if (recipe.denoise) {
      // Denoise reads the history (colour and count) and features accumulate (and
      // the extra stage) wrote; with feedback its first pass writes the colour
      // back. Its buffers were last read by the previous frame (ordered by the
      // barrier before raytrace), and the guide written by raytrace (the
      // barrier before accumulate).
      // With the tonemap fused into its last pass it also overwrites the rgba8
      // image, which the previous frame's copy or presentation read.
      vk::ImageBarrier before_denoise[] = {
          {hist_out.image, kCompute, kWrite, kCompute, kRead | kWrite, kGeneral, kGeneral},
          before_read(hist.features[1 - p]),
          before_write(res_.ldr),
      };
      vk::image_barriers(ctx_, cmd, before_denoise, fused_tonemap ? 3 : 2);
      vk::begin_stage(ctx_, cmd, slot.timer, kStageDenoise);
      record_denoise(ctx_, cmd, denoise_, slot_index, p, res_.denoise, w, h);
      vk::end_stage(ctx_, cmd, slot.timer, kStageDenoise);
      slot.recorded[kStageDenoise] = true;
    }
  }

  if (settings_.tonemap && !fused_tonemap && !recipe.display_in_accumulate) {
    // Tonemap reads the accumulated colour (or the raw or denoised colour,
    // made visible above) and overwrites the rgba8 image, which the previous
    // frame's copy or presentation read.
    vk::ImageBarrier before_tonemap[] = {before_write(res_.ldr), before_read(hist_out)};
    vk::image_barriers(ctx_, cmd, before_tonemap, acc ? 2 : 1);
    vk::begin_stage(ctx_, cmd, slot.timer, kStageTonemap);
    const uint32_t input = recipe.denoise ? kTonemapDenoised : acc ? p : kTonemapRaw + p;
    record_tonemap(cmd, tonemap_, slot_index, input, w, h);
    vk::end_stage(ctx_, cmd, slot.timer, kStageTonemap);
    slot.recorded[kStageTonemap] = true;
  }

  if (recipe.readback) record_readback(cmd, recipe);
  if (recipe.present && settings_.tonemap) recipe.present->record(cmd, res_.ldr);
  VK_CHECK(vkEndCommandBuffer(cmd));
}

void Renderer::record_readback(VkCommandBuffer cmd, const FrameRecipe& recipe) {
  // The copies read what the stages wrote, in the copy layout; afterwards
  // the images return to GENERAL for the next frame's shaders.
  const uint32_t p = parity_;
  std::vector<std::pair<const vk::Image*, const vk::Buffer*>> copies;
  std::vector<std::pair<const vk::Buffer*, const vk::Buffer*>> buffer_copies = {{&res_.raw[p], &res_.readback_raw}};
  if (accumulating()) {
    copies.push_back({&res_.history.colour[1 - p], &res_.readback_colour});
    copies.push_back({&res_.mask, &res_.readback_mask});
    readback_dump_ = recipe.dump && settings_.debug_outputs;
    if (readback_dump_) {
      copies.push_back({&res_.debug_colour, &res_.readback_debug_colour});
      copies.push_back({&res_.debug_distance, &res_.readback_debug_distance});
      copies.push_back({&res_.debug_position, &res_.readback_debug_position});
    }
    readback_denoised_ = recipe.denoise;
    if (recipe.denoise) {
      buffer_copies.push_back({&res_.denoise.denoised, &res_.readback_denoised});
      buffer_copies.push_back({&res_.denoise.guide, &res_.readback_guide});
    }
  }
  if (settings_.tonemap) copies.push_back({&res_.ldr, &res_.readback_ldr});
  std::vector<vk::ImageBarrier> to_copy, to_general;
  for (const auto& [img, buf] : copies) {
    to_copy.push_back({img->image, kCompute, kWrite, kCopy, kCopyRead, kGeneral, kCopySrc});
    to_general.push_back({img->image, kCopy, kCopyRead, kCompute, kRead | kWrite, kCopySrc, kGeneral});
  }
  vk::image_barriers(ctx_, cmd, to_copy.data(), uint32_t(to_copy.size()));
  // The buffers (the raw colour, the denoised colour and the guide): the
  // shaders' writes before the copies read them.
  vk::memory_barrier(ctx_, cmd, kCompute, kWrite, kCopy, kCopyRead);
  for (const auto& [from, to] : buffer_copies) {
    VkBufferCopy whole{0, 0, from->size};
    vkCmdCopyBuffer(cmd, from->buffer, to->buffer, 1, &whole);
  }
  for (const auto& [img, buf] : copies) copy_image_to_buffer(cmd, *img, *buf);
  vk::image_barriers(ctx_, cmd, to_general.data(), uint32_t(to_general.size()));
  // The host reads the buffers once the frame's fence has signalled.
  vk::memory_barrier(ctx_, cmd, kCopy, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
                     VK_ACCESS_2_HOST_READ_BIT);
}

FrameStats Renderer::wait(Slot& slot) {
  if (!slot.pending) return last_stats_;
  // The watchdog: a dispatch that never ends (a shader's endless loop, a
  // driver fault) ends the run, naming the frame, instead of hanging it.
  const double limit_s = watchdog_limit_s(settings_, longest_frame_s_, any_finished_);
  const uint64_t timeout_ns = settings_.watchdog_s < 0 ? UINT64_MAX : uint64_t(limit_s * 1e9);
  const VkResult r = vkWaitForFences(ctx_.device, 1, &slot.fence, VK_TRUE, timeout_ns);
  if (r == VK_TIMEOUT) {
    hung_ = true;
    ctx_.abandoned = true;
    char what[160];
    std::snprintf(what, sizeof(what), "frame %u did not finish within %.1f s (the watchdog, --watchdog): a hung dispatch",
                  slot.frame, limit_s);
    throw HungError(what);
  }
  if (r != VK_SUCCESS) vk::fail_while(r, "waiting for frame " + std::to_string(slot.frame));
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - slot.submitted).count();
  longest_frame_s_ = std::max(longest_frame_s_, took_s);
  any_finished_ = true;
  VK_CHECK(vkResetFences(ctx_.device, 1, &slot.fence));
  slot.pending = false;
  FrameStats stats;
  stats.frame = slot.frame;
  auto ms = vk::read_ms(ctx_, slot.timer, std::vector<bool>(slot.recorded.begin(), slot.recorded.end()));
  for (uint32_t s = 0; s < kStageCount; ++s) stats.stage_ms[s] = ms[s];
  last_stats_ = stats;
  finished_.push_back(stats);
  return stats;
}

void Renderer::submit_frame(const CameraPose& pose, uint32_t frame_index, bool readback, bool dump,
                            const PresentHook* present) {
  const uint32_t slot_index = next_slot_;
  next_slot_ = (next_slot_ + 1) % kFrameSlots;
  Slot& slot = slots_[slot_index];
  wait(slot);  // the slot's uniforms and command buffer are free again

  const float aspect = float(settings_.width) / float(settings_.height);
  const CameraBasis basis = camera_basis(pose, aspect);
  const CameraPose prev = previous_pose_.value_or(pose);
  const CameraBasis prev_basis = camera_basis(prev, aspect);
  const bool cut = previous_pose_ && is_camera_cut(prev, pose, settings_.cut_threshold);
  const bool still = previous_pose_ && prev.position == pose.position && prev.look_at == pose.look_at &&
                     prev.up == pose.up && prev.vfov_deg == pose.vfov_deg;

  gpu::FrameUniforms u{};
  u.cam_origin = glm::vec4(basis.origin, 1.0f);
  u.cam_top_left = glm::vec4(basis.top_left, 0.0f);
  u.cam_horizontal = glm::vec4(basis.horizontal, 0.0f);
  u.cam_vertical = glm::vec4(basis.vertical, 0.0f);
  u.sky_a = glm::vec4(scene_.sky.a, 0.0f);
  u.sky_b = glm::vec4(scene_.sky.b, 0.0f);
  u.sky_kind = scene_.sky.kind == SkyKind::kGradient ? gpu::kSkyGradient : gpu::kSkyConstant;
  u.width = settings_.width;
  u.height = settings_.height;
  u.frame = frame_index;
  u.seed = settings_.seed;
  u.exposure = std::exp2(settings_.exposure);
  u.history_valid = (history_valid_ && !cut) ? 1u : 0u;
  u.camera_still = still ? 1u : 0u;
  u.inv_view_proj = glm::inverse(view_projection(basis));
  u.prev_view_proj = view_projection(prev_basis);
  // In double: a camera 1e5 from the origin moving by millimetres.
  u.cam_delta = glm::vec4(glm::vec3(glm::dvec3(pose.position) - glm::dvec3(prev.position)), 0.0f);
  u.alpha = settings_.alpha;
  u.alpha_floor = settings_.alpha_floor;
  u.reject_threshold = settings_.reject_threshold;
  u.prev_cam_top_left = glm::vec4(prev_basis.top_left, 0.0f);
  u.prev_cam_horizontal = glm::vec4(prev_basis.horizontal, 0.0f);
  u.prev_cam_vertical = glm::vec4(prev_basis.vertical, 0.0f);
  u.colour_test = glm::vec4(settings_.clip_gamma, settings_.clamp_k, settings_.fast_alpha, settings_.fast_trusted);
  // With a trace fraction below 1, the frame's own samples are the traced pixels'.
  u.trace_pattern = trace_divisor() | (trace_phase(trace_divisor(), settings_.seed, frame_index) << 8) |
                    (frame_index == settings_.debug_hang_frame ? gpu::kTraceDebugHang : 0u);
  const double frame_samples = double(settings_.width) * settings_.height * settings_.spp / trace_divisor();
  u.extra = glm::uvec4(settings_.extra_spp, uint32_t(std::min(4e9, settings_.extra_budget * frame_samples)),
                       settings_.spp, glm::floatBitsToUint(settings_.extra_agree));
  const uint32_t prev_frame = previous_frame_.value_or(frame_index);
  u.jitter = glm::vec4(frame_jitter(settings_.seed, frame_index), frame_jitter(settings_.seed, prev_frame));
  // The tonemap fused into the last stage that writes a pixel: the denoise
  // stage's last pass when it runs (denoise_.tonemap), else accumulate and the
  // extra stage, which write the history.
  const bool denoise = denoise_on_ && accumulating();
  const bool display_in_accumulate = accumulating() && settings_.tonemap && settings_.fuse_tonemap && !denoise;
  u.display = glm::uvec4(display_in_accumulate ? 1u : 0u, 0u, 0u, 0u);
  std::memcpy(slot.uniforms.mapped, &u, sizeof(u));
  slot.frame = frame_index;
  // Extra samples go to pixels that lose their history under a moving camera;
  // a reset (first frame, cut, resize) or a still camera takes none.
  FrameRecipe recipe;
  recipe.readback = readback;
  recipe.dump = dump;
  recipe.still = still && u.history_valid;
  recipe.extra = extra_.pipeline.pipeline && mode_ == gpu::kAccumReproject && u.history_valid && !still;
  recipe.denoise = denoise;
  recipe.display_in_accumulate = display_in_accumulate;
  recipe.present = present;
  record_frame(slot, slot_index, recipe);

  VkCommandBufferSubmitInfo cb{VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO};
  cb.commandBuffer = slot.cmd;
  VkSubmitInfo2 submit{VK_STRUCTURE_TYPE_SUBMIT_INFO_2};
  submit.commandBufferInfoCount = 1;
  submit.pCommandBufferInfos = &cb;
  // The present blit writes the swapchain image only after it is acquired;
  // presentation waits for the whole frame.
  VkSemaphoreSubmitInfo wait{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
  VkSemaphoreSubmitInfo signal{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
  if (present) {
    wait.semaphore = present->wait;
    wait.stageMask = VK_PIPELINE_STAGE_2_BLIT_BIT;
    signal.semaphore = present->signal;
    signal.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
    submit.waitSemaphoreInfoCount = 1;
    submit.pWaitSemaphoreInfos = &wait;
    submit.signalSemaphoreInfoCount = 1;
    submit.pSignalSemaphoreInfos = &signal;
  }
  // Submit and wait are where a lost device shows: named, so that the message
  // says which frame (exit 75, the frames before it on disk). The debug switch
  // --debug-fail submit:N stands in for a lost device here.
  const VkResult r = ctx_.inject(vk::Fault::kSubmit) ? VK_ERROR_DEVICE_LOST
                                                     : ctx_.queue_submit2(ctx_.queue, 1, &submit, slot.fence);
  if (r != VK_SUCCESS) vk::fail_while(r, "submitting frame " + std::to_string(frame_index));
  slot.pending = true;
  slot.submitted = std::chrono::steady_clock::now();

  previous_pose_ = pose;
  previous_frame_ = frame_index;
  if (accumulating()) {
    parity_ = 1 - parity_;
    history_valid_ = true;
  }
}

uint32_t Renderer::wait_next_slot() {
  wait(slots_[next_slot_]);
  return next_slot_;
}

FrameStats Renderer::finish() {
  // Oldest first, so last_stats_ ends on the newest frame.
  for (uint32_t i = 0; i < kFrameSlots; ++i) wait(slots_[(next_slot_ + i) % kFrameSlots]);
  return last_stats_;
}

std::array<uint64_t, gpu::kRayCounts> Renderer::ray_counts() const {
  std::array<uint64_t, gpu::kRayCounts> out{};
  const auto* c = static_cast<const uint32_t*>(raytrace_.ray_count.mapped);
  for (uint32_t k = 0; k < gpu::kRayCounts; ++k) out[k] = c[k];
  return out;
}

std::vector<FrameStats> Renderer::take_finished() {
  std::vector<FrameStats> out;
  out.swap(finished_);
  return out;
}

FrameImages Renderer::read_back() const {
  try {
    return copy_frame_images(res_, accumulating(), readback_dump_, readback_denoised_);
  } catch (const std::bad_alloc&) {
    throw TransientError("out of host memory copying frame " + std::to_string(last_stats_.frame) +
                         "'s images to the host (" + std::to_string(settings_.width) + "x" +
                         std::to_string(settings_.height) + ")");
  }
}

}  // namespace ag
