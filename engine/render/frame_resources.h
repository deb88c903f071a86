// frame_resources.h: the renderer's images and buffers of one size: what the
// stages hand each other within a frame and across frames (the history), and
// the host-visible buffers a read-back frame copies them to. Planned from the
// settings, added up and checked against the device's and the host's memory
// before any is allocated, made in one list and destroyed in reverse.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <string>
#include <vector>

#include "render/accumulate_stage.h"
#include "render/denoise_stage.h"
#include "render/settings.h"
#include "vk/resources.h"

namespace ag {

namespace vk {
class Context;
}

// Host copies of a frame's images (row-major, top row first).
struct FrameImages {
  uint32_t frame = 0;
  uint32_t width = 0, height = 0;
  std::vector<float> raw;         // rgba32f: this frame's raytraced colour
  std::vector<float> distance;    // first-hit distance, +inf for the sky
  std::vector<float> colour;      // rgba32f: the output (denoised, accumulated, or raw without accumulation), alpha 1
  std::vector<float> accumulated; // rgba32f: the accumulated colour before the denoise stage (empty without it)
  std::vector<float> count;       // frames accumulated per pixel (empty without accumulation)
  std::vector<uint8_t> ldr;       // rgba8 sRGB (empty when tonemap is off)
  std::vector<uint32_t> mask;     // kMask* bits (empty without accumulation)
  std::vector<float> history;     // rgba32f reprojected history (debug outputs only)
  std::vector<float> history_distance;  // its distance (debug outputs only)
  std::vector<float> history_position;  // rgba32f: xy where it was fetched in the old image, z chain-solver
                                        // iterations, w its residual; -1 where not reprojected (debug outputs only)
  // With the denoise stage: the variance of the luma of each pixel's mean
  // illumination that the filter started from, and the guide of sample 0
  // (rgb albedo, xyz normal, depth: shared.h kRtBindingGuide).
  std::vector<float> variance, albedo, normal, guide_depth;
};

// What a renderer's settings need made.
struct ResourcePlan {
  bool accumulate = false;  // the history, mask and their read-backs
  bool debug = false;       // the frame dump's reprojected history
  bool chain = false;       // the specular chains' images
  uint32_t colour_tests = 0;  // shared.h kReprojClip | kReprojClamp | kReprojNeighbourhood (reproject only)
  bool fast = false;        // the short history (clip or clamp)
  bool extra = false;       // the extra-sample list
  bool tonemap = false;     // the rgba8 image
  bool denoise = false;     // the denoise stage's buffers and the history's features
  bool denoise_half = false;  // and its coarse grid's (RenderSettings::denoise_half)
};
ResourcePlan plan_resources(const RenderSettings& s, bool chain);

struct FrameResources {
  uint32_t width = 0, height = 0;
  ResourcePlan plan;
  // Every image and buffer below, in the order they were made.
  std::vector<vk::Image*> images;
  std::vector<vk::Buffer*> buffers;
  vk::Buffer extra_list;  // shared.h ExtraListHeader and its entries (a stand-in without extra samples)
  // The raytrace outputs, two copies: with accumulation a frame writes one
  // and its accumulate reads the other, the previous frame's, as what the
  // history's pixels showed (accumulate_stage.h); without it there is only
  // copy 0. Frame parity p writes copy p (Renderer::parity_, which stays 0
  // without accumulation).
  std::array<vk::Buffer, 2> raw;  // vec4 a pixel: rgb colour, a first-hit distance (shared.h kRtBindingColour)
  std::array<vk::Image, 2> target;  // rgba32f: the specular chain's target (1x1 without chains)
  std::array<vk::Image, 2> chain;   // r32ui: the specular chain (1x1 without chains)
  HistoryImages history;
  vk::Image mask;         // r32ui, accumulate output
  vk::Image debug_colour, debug_distance, debug_position;  // reprojected history (1x1 unless debug outputs)
  vk::Image ldr;          // rgba8, tonemap output
  DenoiseBuffers denoise; // 1-element stand-ins without the denoise stage
  vk::Buffer readback_raw, readback_colour, readback_ldr, readback_mask;
  vk::Buffer readback_debug_colour, readback_debug_distance, readback_debug_position;
  vk::Buffer readback_denoised, readback_guide;
};

// Checks the plan against the device's image limit and memory (InputError
// naming --size), then makes everything. what: the mode, for the message.
void create_frame_resources(const vk::Context& ctx, FrameResources& r, uint32_t width, uint32_t height,
                            const ResourcePlan& plan, const std::string& what);
void destroy_frame_resources(const vk::Context& ctx, FrameResources& r);
// The host copies of a frame whose read-back copies finished. accumulated:
// it accumulated; debug: it also copied the dump's images; denoised: it ran
// the denoise stage and copied its output and guide (the output is then the
// denoised colour, and `accumulated` the history).
FrameImages copy_frame_images(const FrameResources& r, bool accumulated, bool debug, bool denoised);

}  // namespace ag
