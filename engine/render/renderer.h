// renderer.h: owns the stages, the frame slots (command buffer, fence,
// uniforms, timestamps) and the images and buffers of one size
// (frame_resources.h), and records one frame: raytrace, then
// reprojection-accumulate (and the extra stage), then denoise, then tonemap,
// with the barriers between them written out in order in record_frame.
// History images persist from frame to frame and are ping-ponged, never copied.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <chrono>
#include <functional>
#include <cstdint>
#include <optional>
#include <vector>

#include "camera/camera.h"
#include "render/accumulate_stage.h"
#include "render/denoise_stage.h"
#include "render/extra_stage.h"
#include "render/frame_resources.h"
#include "render/raytrace_stage.h"
#include "render/settings.h"
#include "render/tonemap_stage.h"
#include "scene/scene.h"
#include "shared.h"
#include "vk/resources.h"
#include "vk/timer.h"

namespace ag {

namespace vk {
class Context;
}

// GPU milliseconds per stage of one finished frame; negative = not recorded.
struct FrameStats {
  uint32_t frame = 0;
  std::array<double, kStageCount> stage_ms = unrecorded();
  static std::array<double, kStageCount> unrecorded() {
    std::array<double, kStageCount> a;
    a.fill(-1.0);
    return a;
  }
};

// What presentation adds to a frame (the window): the submit waits for the
// swapchain image and signals when the frame is done, and record() appends the
// commands that bring the rgba8 image to the swapchain image.
struct PresentHook {
  VkSemaphore wait = VK_NULL_HANDLE;    // signalled by vkAcquireNextImageKHR
  VkSemaphore signal = VK_NULL_HANDLE;  // waited for by vkQueuePresentKHR
  std::function<void(VkCommandBuffer cmd, const vk::Image& ldr)> record;
};

// What one frame records, decided by submit_frame.
struct FrameRecipe {
  bool readback = false;  // copy the frame's images to host memory
  bool dump = false;      // and the reprojected history (the frame dump)
  bool still = false;     // the camera did not move and the history holds: the plain accumulate pipeline
  bool extra = false;     // the extra-sample stage
  bool denoise = false;   // the denoise stage
  bool display_in_accumulate = false;  // accumulate (and the extra stage) tonemap, no tonemap dispatch
  const PresentHook* present = nullptr;
};

// The fence wait's limit for the next frame, seconds (RenderSettings::watchdog_s 0):
// 20 times the longest frame this renderer finished since it was made or
// resized, at least 10 s; before any, 300 s or 1 us a sample, whichever is
// longer (a first frame of many samples may take that long on a CPU).
double watchdog_limit_s(const RenderSettings& s, double longest_frame_s, bool any_finished);

// Frame f's offset of sample 0 inside every pixel (FrameUniforms.jitter).
glm::vec2 frame_jitter(uint32_t seed, uint32_t frame);

class Renderer {
 public:
  // Two slots: the CPU records frame n+1 while the GPU runs frame n.
  static constexpr uint32_t kFrameSlots = 2;

  Renderer(vk::Context& ctx, const Scene& scene, const RenderSettings& settings);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Records and submits one frame seen from pose. With readback, the frame
  // also copies its images to host memory, for read_back() once it finished.
  // With debug outputs (RenderSettings::debug_outputs) and dump, it also
  // keeps the reprojected history. A present hook brings it to the window.
  void submit_frame(const CameraPose& pose, uint32_t frame_index, bool readback, bool dump = false,
                    const PresentHook* present = nullptr);

  // The next frame starts history over (the window's R key, a cut).
  void reset_history() { history_valid_ = false; }
  // Accumulation mode from now on (shared.h kAccum*), up to the one the
  // renderer was made with (reproject allows all three); leaving none resets history.
  void set_accumulate(uint32_t mode);
  uint32_t accumulate() const { return mode_; }
  void set_alpha(float alpha) { settings_.alpha = alpha; }
  // The denoise stage on or off from now on (on only if the renderer was made with it).
  void set_denoise(bool on) { denoise_on_ = on && denoise_.passes > 0; }
  bool denoise() const { return denoise_on_; }
  // Samples per pixel is compiled into the raytrace pipeline: this rebuilds
  // the size-dependent state like resize() does.
  void set_spp(uint32_t spp);
  // New size: waits for the device, recreates the size-dependent images, resets history.
  void resize(uint32_t width, uint32_t height);

  // The slot the next submit_frame uses, after waiting until that slot's
  // previous frame has finished (per-frame synchronisation: the window then
  // reuses that slot's acquire semaphore safely).
  uint32_t wait_next_slot();

  // Waits for every submitted frame; the stats of the last one.
  FrameStats finish();
  // Stats of the frames finished since the last call, oldest first. A frame
  // loop calls it every frame, or the list grows with the run.
  std::vector<FrameStats> take_finished();
  // With RenderSettings::count_rays: the rays cast since the renderer was made
  // (shared.h kRayCount*), complete for the frames finish() waited for.
  std::array<uint64_t, gpu::kRayCounts> ray_counts() const;
  // Throws TransientError when the host has no memory for the copies.
  FrameImages read_back() const;

  const RenderSettings& settings() const { return settings_; }
  // The scene as the shaders read it: its layout, the BVH's size and build time.
  const SceneBuffers& scene_buffers() const { return raytrace_.scene; }
  // The image the tonemap writes (rgba8), for presentation.
  const vk::Image& ldr_image() const { return res_.ldr; }

 private:
  struct Slot {
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;
    vk::Buffer uniforms;
    vk::StageTimer timer;
    bool pending = false;  // submitted and not yet waited for
    std::array<bool, kStageCount> recorded{};
    uint32_t frame = 0;
    std::chrono::steady_clock::time_point submitted;
  };

  void create();  // the constructor's work: the pools, the frame slots, then create_size_dependent
  void create_size_dependent();
  void destroy_size_dependent();
  void release();  // everything the renderer made (the destructor, or a constructor that failed)
  void record_frame(Slot& slot, uint32_t slot_index, const FrameRecipe& recipe);
  void record_readback(VkCommandBuffer cmd, const FrameRecipe& recipe);
  FrameStats wait(Slot& slot);
  bool accumulating() const { return mode_ != 0; }
  // This frame's trace fraction (shared.h kTrace*): every pixel without accumulation.
  uint32_t trace_divisor() const { return accumulating() ? settings_.trace_divisor : gpu::kTraceAll; }

  vk::Context& ctx_;
  const Scene& scene_;
  RenderSettings settings_;

  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  VkDescriptorPool descriptor_pool_ = VK_NULL_HANDLE;
  std::array<Slot, kFrameSlots> slots_;
  uint32_t next_slot_ = 0;
  FrameStats last_stats_;
  std::vector<FrameStats> finished_;

  // The watchdog (watchdog_limit_s): the longest frame so far, submit to fence.
  double longest_frame_s_ = 0.0;
  bool any_finished_ = false;
  bool hung_ = false;  // a frame outlived the watchdog: nothing is waited for or destroyed
  bool readback_dump_ = false;  // the last read-back frame also copied the debug images
  bool readback_denoised_ = false;  // and the denoised colour
  uint32_t mode_ = 0;  // this frame's accumulation (<= settings_.accumulate)
  // History state: parity_ is the history image the next frame reads.
  uint32_t parity_ = 0;
  bool history_valid_ = false;
  std::optional<CameraPose> previous_pose_;
  std::optional<uint32_t> previous_frame_;

  FrameResources res_;  // the images and buffers of this size
  bool denoise_on_ = false;

  RaytraceStage raytrace_;
  AccumulateStage accumulate_;
  ExtraStage extra_;  // only with extra samples (RenderSettings::extra_spp)
  TonemapStage tonemap_;
  DenoiseStage denoise_;  // only with RenderSettings::denoise
};

}  // namespace ag
