#include "render/renderer.h"

#include <cmath>
#include <cstring>
#include <string>

#include "shared.h"
#include "util/error.h"
#include "vk/barrier.h"
#include "vk/check.h"
#include "vk/context.h"

namespace ag {
namespace {

constexpr VkImageLayout kGeneral = VK_IMAGE_LAYOUT_GENERAL;

gpu::FrameUniforms frame_uniforms(const Scene& scene, const RenderSettings& s, const CameraPose& pose,
                                  uint32_t frame) {
  CameraBasis b = camera_basis(pose, float(s.width) / float(s.height));
  gpu::FrameUniforms u{};
  u.cam_origin = glm::vec4(b.origin, 1.0f);
  u.cam_top_left = glm::vec4(b.top_left, 0.0f);
  u.cam_horizontal = glm::vec4(b.horizontal, 0.0f);
  u.cam_vertical = glm::vec4(b.vertical, 0.0f);
  u.sky_a = glm::vec4(scene.sky.a, 0.0f);
  u.sky_b = glm::vec4(scene.sky.b, 0.0f);
  u.sky_kind = scene.sky.kind == SkyKind::kGradient ? gpu::kSkyGradient : gpu::kSkyConstant;
  u.width = s.width;
  u.height = s.height;
  u.frame = frame;
  u.seed = s.seed;
  u.exposure = std::exp2(s.exposure);
  return u;
}

void copy_image_to_buffer(VkCommandBuffer cmd, const vk::Image& img, const vk::Buffer& buf) {
  VkBufferImageCopy region{};
  region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.imageExtent = {img.width, img.height, 1};
  vkCmdCopyImageToBuffer(cmd, img.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, buf.buffer, 1, &region);
}

}  // namespace

Renderer::Renderer(vk::Context& ctx, const Scene& scene, const RenderSettings& settings)
    : ctx_(ctx), scene_(scene), settings_(settings) {
  const uint32_t limit = ctx.properties.limits.maxImageDimension2D;
  if (settings.width == 0 || settings.height == 0 || settings.width > limit || settings.height > limit)
    throw InputError("--size: " + std::to_string(settings.width) + "x" + std::to_string(settings.height) +
                     " is outside this device's image limit 1.." + std::to_string(limit));
  const uint32_t w = settings.width, h = settings.height;

  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool_info.queueFamilyIndex = ctx.queue_family;
  VK_CHECK(vkCreateCommandPool(ctx.device, &pool_info, nullptr, &command_pool_));

  // Sized for every stage's sets in every slot; stages allocate from it once.
  VkDescriptorPoolSize sizes[] = {
      {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 8 * kFrameSlots},
      {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 8 * kFrameSlots},
      {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 16 * kFrameSlots},
  };
  VkDescriptorPoolCreateInfo dp{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dp.maxSets = 8 * kFrameSlots;
  dp.poolSizeCount = 3;
  dp.pPoolSizes = sizes;
  VK_CHECK(vkCreateDescriptorPool(ctx.device, &dp, nullptr, &descriptor_pool_));

  std::vector<VkBuffer> uniform_buffers;
  for (auto& slot : slots_) {
    VkCommandBufferAllocateInfo cb{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cb.commandPool = command_pool_;
    cb.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    cb.commandBufferCount = 1;
    VK_CHECK(vkAllocateCommandBuffers(ctx.device, &cb, &slot.cmd));
    VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VK_CHECK(vkCreateFence(ctx.device, &fi, nullptr, &slot.fence));
    slot.uniforms = vk::create_host_buffer(ctx, sizeof(gpu::FrameUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT);
    slot.timer = vk::create_stage_timer(ctx, kStageCount);
    uniform_buffers.push_back(slot.uniforms.buffer);
  }

  colour_ = vk::create_storage_image(ctx, w, h, VK_FORMAT_R32G32B32A32_SFLOAT);
  distance_ = vk::create_storage_image(ctx, w, h, VK_FORMAT_R32_SFLOAT);
  if (settings.tonemap) ldr_ = vk::create_storage_image(ctx, w, h, VK_FORMAT_R8G8B8A8_UNORM);
  const VkBufferUsageFlags dst = VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  readback_colour_ = vk::create_host_buffer(ctx, VkDeviceSize(w) * h * 16, dst);
  readback_distance_ = vk::create_host_buffer(ctx, VkDeviceSize(w) * h * 4, dst);
  if (settings.tonemap) readback_ldr_ = vk::create_host_buffer(ctx, VkDeviceSize(w) * h * 4, dst);

  raytrace_ = create_raytrace_stage(ctx, scene, settings, descriptor_pool_, uniform_buffers, colour_, distance_);
  if (settings.tonemap) tonemap_ = create_tonemap_stage(ctx, descriptor_pool_, uniform_buffers, colour_, ldr_);

  // Every image moves from UNDEFINED to GENERAL once, here; the compute stages
  // use GENERAL, and read-back copies go to TRANSFER_SRC_OPTIMAL and back.
  // Never returning to UNDEFINED keeps persistent images (history) from being
  // discarded.
  VkCommandBuffer cmd = slots_[0].cmd;
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(cmd, &begin));
  std::vector<vk::ImageBarrier> init;
  for (const vk::Image* img : {&colour_, &distance_, &ldr_})
    if (img->image)
      init.push_back({img->image, VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                      VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_IMAGE_LAYOUT_UNDEFINED, kGeneral});
  vk::image_barriers(ctx, cmd, init.data(), uint32_t(init.size()));
  VK_CHECK(vkEndCommandBuffer(cmd));
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &cmd;
  VK_CHECK(vkQueueSubmit(ctx.queue, 1, &submit, slots_[0].fence));
  VK_CHECK(vkWaitForFences(ctx.device, 1, &slots_[0].fence, VK_TRUE, UINT64_MAX));
  VK_CHECK(vkResetFences(ctx.device, 1, &slots_[0].fence));
}

Renderer::~Renderer() {
  // Nothing is destroyed while a submitted frame may still use it.
  vkDeviceWaitIdle(ctx_.device);
  destroy(ctx_, tonemap_);
  destroy(ctx_, raytrace_);
  vk::destroy(ctx_, readback_ldr_);
  vk::destroy(ctx_, readback_distance_);
  vk::destroy(ctx_, readback_colour_);
  vk::destroy(ctx_, ldr_);
  vk::destroy(ctx_, distance_);
  vk::destroy(ctx_, colour_);
  for (auto& slot : slots_) {
    vk::destroy(ctx_, slot.timer);
    vk::destroy(ctx_, slot.uniforms);
    if (slot.fence) vkDestroyFence(ctx_.device, slot.fence, nullptr);
  }
  if (descriptor_pool_) vkDestroyDescriptorPool(ctx_.device, descriptor_pool_, nullptr);
  if (command_pool_) vkDestroyCommandPool(ctx_.device, command_pool_, nullptr);
}

void Renderer::record_frame(Slot& slot, uint32_t slot_index, bool readback) {
  VkCommandBuffer cmd = slot.cmd;
  const uint32_t w = settings_.width, h = settings_.height;
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(cmd, &begin));
  vk::reset(ctx_, cmd, slot.timer);
  slot.recorded = {};

  // Write-after-read across frames: the previous frame's tonemap and copies
  // read colour and distance; they finish before raytrace overwrites them.
  const auto compute = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
  const auto copy = VK_PIPELINE_STAGE_2_COPY_BIT;
  const auto read = VK_ACCESS_2_SHADER_STORAGE_READ_BIT;
  const auto write = VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT;
  const auto copy_read = VK_ACCESS_2_TRANSFER_READ_BIT;
  vk::ImageBarrier before_raytrace[] = {
      {colour_.image, compute | copy, read | copy_read, compute, write, kGeneral, kGeneral},
      {distance_.image, compute | copy, read | copy_read, compute, write, kGeneral, kGeneral},
  };
  vk::image_barriers(ctx_, cmd, before_raytrace, 2);
  vk::begin_stage(ctx_, cmd, slot.timer, kStageRaytrace);
  record_raytrace(cmd, raytrace_, slot_index, w, h);
  vk::end_stage(ctx_, cmd, slot.timer, kStageRaytrace);
  slot.recorded[kStageRaytrace] = true;

  if (settings_.tonemap) {
    // Tonemap reads the colour raytrace wrote, and overwrites the rgba8 image
    // the previous frame's copy may still be reading.
    vk::ImageBarrier before_tonemap[] = {
        {colour_.image, compute, write, compute, read, kGeneral, kGeneral},
        {ldr_.image, copy, copy_read, compute, write, kGeneral, kGeneral},
    };
    vk::image_barriers(ctx_, cmd, before_tonemap, 2);
    vk::begin_stage(ctx_, cmd, slot.timer, kStageTonemap);
    record_tonemap(cmd, tonemap_, slot_index, w, h);
    vk::end_stage(ctx_, cmd, slot.timer, kStageTonemap);
    slot.recorded[kStageTonemap] = true;
  }

  if (readback) {
    // The copies read what the compute stages wrote, in the layout made for
    // copies; afterwards the images return to GENERAL for the next frame.
    const auto src = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
    const uint32_t n = settings_.tonemap ? 3 : 2;
    vk::ImageBarrier before_copy[] = {
        {colour_.image, compute, write, copy, copy_read, kGeneral, src},
        {distance_.image, compute, write, copy, copy_read, kGeneral, src},
        {ldr_.image, compute, write, copy, copy_read, kGeneral, src},
    };
    vk::image_barriers(ctx_, cmd, before_copy, n);
    copy_image_to_buffer(cmd, colour_, readback_colour_);
    copy_image_to_buffer(cmd, distance_, readback_distance_);
    if (settings_.tonemap) copy_image_to_buffer(cmd, ldr_, readback_ldr_);
    vk::ImageBarrier after_copy[] = {
        {colour_.image, copy, copy_read, compute, read | write, src, kGeneral},
        {distance_.image, copy, copy_read, compute, read | write, src, kGeneral},
        {ldr_.image, copy, copy_read, compute, read | write, src, kGeneral},
    };
    vk::image_barriers(ctx_, cmd, after_copy, n);
    // The host reads the buffers once the frame's fence has signalled.
    vk::memory_barrier(ctx_, cmd, copy, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_HOST_READ_BIT);
  }
  VK_CHECK(vkEndCommandBuffer(cmd));
}

FrameStats Renderer::wait(Slot& slot) {
  if (!slot.pending) return last_stats_;
  VK_CHECK(vkWaitForFences(ctx_.device, 1, &slot.fence, VK_TRUE, UINT64_MAX));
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

void Renderer::submit_frame(const CameraPose& pose, uint32_t frame_index, bool readback) {
  const uint32_t slot_index = next_slot_;
  next_slot_ = (next_slot_ + 1) % kFrameSlots;
  Slot& slot = slots_[slot_index];
  wait(slot);  // the slot's uniforms and command buffer are free again

  gpu::FrameUniforms u = frame_uniforms(scene_, settings_, pose, frame_index);
  std::memcpy(slot.uniforms.mapped, &u, sizeof(u));
  slot.frame = frame_index;
  record_frame(slot, slot_index, readback);

  VkCommandBufferSubmitInfo cb{VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO};
  cb.commandBuffer = slot.cmd;
  VkSubmitInfo2 submit{VK_STRUCTURE_TYPE_SUBMIT_INFO_2};
  submit.commandBufferInfoCount = 1;
  submit.pCommandBufferInfos = &cb;
  VK_CHECK(ctx_.queue_submit2(ctx_.queue, 1, &submit, slot.fence));
  slot.pending = true;
}

FrameStats Renderer::finish() {
  // Oldest first, so last_stats_ ends on the newest frame.
  for (uint32_t i = 0; i < kFrameSlots; ++i) wait(slots_[(next_slot_ + i) % kFrameSlots]);
  return last_stats_;
}

std::vector<FrameStats> Renderer::take_finished() {
  std::vector<FrameStats> out;
  out.swap(finished_);
  return out;
}

FrameImages Renderer::read_back() const {
  FrameImages out;
  out.width = settings_.width;
  out.height = settings_.height;
  const size_t n = size_t(out.width) * out.height;
  out.colour.resize(4 * n);
  out.distance.resize(n);
  std::memcpy(out.colour.data(), readback_colour_.mapped, 4 * n * sizeof(float));
  std::memcpy(out.distance.data(), readback_distance_.mapped, n * sizeof(float));
  if (settings_.tonemap) {
    out.ldr.resize(4 * n);
    std::memcpy(out.ldr.data(), readback_ldr_.mapped, 4 * n);
  }
  return out;
}

}  // namespace ag
